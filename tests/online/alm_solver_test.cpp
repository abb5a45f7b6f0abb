#include "online/alm_solver.h"

#include <catch2/catch.hpp>

#include <cstdio>
#include <iostream>

#include "online/exact_solver.h"
#include "online/nominal_solver.h"
#include "online/structured_solver.h"
#include "tests/online/test_support.h"

namespace almmpc {
namespace {

/// Example 1 at heading φ_d with the stub schedule's W (Riccati) and α_u = 0.5.
Prediction<2, double> ExampleOnePrediction(double heading_rad) {
  const VehicleParams<double> vehicle{0.2, 0.1};
  const OperatingPoint<double> op = test::ExampleOneOperatingPoint(heading_rad);
  const StateMatrix<double> a = ErrorModelA(op, vehicle);
  const InputMatrix<double> b = ErrorModelB(op, vehicle);
  PredictionWeights<double> w;  // defaults: Q1 = 2I, Q2 = 0.05I, γ̄ = 0.9, Δ_u = 1, M_u = 10
  w.W = test::SolveRiccati(a, b, w.Q1, w.Q2).W;
  w.alpha_u = 0.5;
  return MakePrediction<2, double>(a, b, w);
}

TEST_CASE("alm stops within max_iterations and reports why: a cap is a truncation of the same loop", "[alm]") {
  // Against the uncapped run (H = 100), whose stop on η took h* iterations: a cap m ≥ h* changes
  // nothing (the same iterations, U, λ and cost, bit for bit); a cap m < h* stops at exactly m
  // with kMaxIterations.
  std::mt19937 rng(9);
  int truncated = 0, unchanged = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const test::RandomInstance instance = test::MakeRandomInstance(rng);
    const Prediction<2, double> p = test::MakeInstancePrediction<2>(instance);
    const SolverResult<2, double> full = SolveAlm(p, instance.x);
    REQUIRE(full.status == SolverStatus::kOk);
    const int natural = full.iterations;
    INFO("trial " << trial << ": the uncapped run stops on eta after " << natural << " iterations");
    REQUIRE(natural >= 1);
    REQUIRE(natural < AlmOptions<double>{}.max_iterations);
    for (int cap : {1, 2, 3, 5, natural, natural + 1, 100}) {
      AlmOptions<double> options;
      options.max_iterations = cap;
      const SolverResult<2, double> capped = SolveAlm(p, instance.x, options);
      CHECK(capped.lambda > p.lambda_low);  // strictly above: the safeguard
      CHECK(internal::AllFinite(capped.U));
      if (cap >= natural) {
        CHECK(capped.status == SolverStatus::kOk);
        CHECK(capped.iterations == natural);
        CHECK(capped.U == full.U);
        CHECK(capped.lambda == full.lambda);
        CHECK(capped.cost == full.cost);
        ++unchanged;
      } else {
        CHECK(capped.status == SolverStatus::kMaxIterations);
        CHECK(capped.iterations == cap);
        ++truncated;
      }
    }
  }
  CHECK(truncated > 0);  // caps below h* were met: some runs need more than one iteration
  CHECK(unchanged > 0);
}

TEST_CASE("alm first iterate is the (36) solution at λ₁ = λ_low (1 + offset)", "[alm]") {
  const Prediction<2, double> p = ExampleOnePrediction(M_PI / 2);
  const StateVector<double> x(-0.1, -0.2, 0.2);
  AlmOptions<double> options;
  options.max_iterations = 1;
  const SolverResult<2, double> result = SolveAlm(p, x, options);
  const double lambda1 = p.lambda_low * (1 + options.lambda_start_offset);
  CHECK(result.lambda == Approx(lambda1).epsilon(1e-15));
  // ω(λ₁) of (35) corrected, formed densely from Q_w, not from the prediction's block
  // eigen-decompositions: γ̄Q_w + γ̄Q_w (λI − γ̄Q_w)⁻¹ γ̄Q_w.
  const test::Mat gqw = p.gamma_bar * test::Mat(p.Qw);
  const test::Mat shifted = lambda1 * test::Mat::Identity(gqw.rows(), gqw.cols()) - gqw;
  const test::Mat omega = gqw + gqw * shifted.ldlt().solve(gqw);
  const test::Mat system = test::Mat(p.Q) + lambda1 * p.f * p.f * test::Mat::Identity(4, 4) +
                           test::Mat(p.F).transpose() * omega * test::Mat(p.F);
  const test::Vec u = -system.ldlt().solve(test::Mat(p.F).transpose() * omega * test::Vec(p.Phi * x));
  CHECK((test::Vec(result.U) - u).norm() <= 1e-6 * u.norm());  // κ(system) ~ 1/offset = 1e6
}

TEST_CASE("alm vs exact on Example 1 states: the gap is measured and printed", "[alm][gap]") {
  // Example 1: T = 0.1, l = 0.2, r = 0.8, v = 0.4, δ = atan(0.25), Q1 = 2I, Q2 = 0.05I, Δ_u = 1,
  // M_u = 10, γ̄ = 0.9, p = 2, x(0) = [−0.1, −0.2, 0.2]; W from Riccati, α_u = 0.5.
  const double headings[] = {M_PI / 2, 0.0, M_PI / 4, M_PI, -M_PI / 2};
  const StateVector<double> states[] = {StateVector<double>(-0.1, -0.2, 0.2), StateVector<double>(0.05, -0.05, 0.1),
                                        StateVector<double>(0.3, 0.1, -0.4), StateVector<double>(0.0, 0.0, 0.5),
                                        StateVector<double>(-0.02, 0.01, 0.0)};
  std::printf(
      "\nALM vs exact, Example 1 (P = 2, W Riccati, alpha_u = 0.5, H = 100, sigma0 = 1, rho = 1, eta = 0.01)\n");
  std::printf("%7s %26s %4s %5s %10s %10s %10s %10s %10s %10s %10s %8s\n", "phi_d", "x", "it", "stop", "lambda_alm",
              "lambda_ex", "|u_alm|", "|u_ex|", "|du|", "J_alm_wc", "J_exact", "gap%");
  double worst_gap = 0, worst_du = 0;
  for (const double heading : headings) {
    const Prediction<2, double> p = ExampleOnePrediction(heading);
    REQUIRE(p.valid);
    for (const StateVector<double>& x : states) {
      const SolverResult<2, double> alm = SolveAlm(p, x);
      const SolverResult<2, double> exact = SolveExact(p, x);
      REQUIRE(IsUsable(alm.status));
      REQUIRE(IsUsable(exact.status));
      CHECK(alm.iterations <= AlmOptions<double>{}.max_iterations);
      const test::ReferenceProblem reference = test::MakeReferenceProblem(p, x);
      // The ALM's input evaluated on the true worst case (independent trust-region solve): it can
      // never beat the exact optimum.
      const double alm_worst = test::WorstCaseCost(reference, test::Vec(alm.U));
      CHECK(alm_worst >= exact.cost * (1 - 1e-9));
      const double gap = (alm_worst - exact.cost) / exact.cost;
      const double du = (alm.u - exact.u).norm();
      worst_gap = std::max(worst_gap, gap);
      worst_du = std::max(worst_du, du);
      char state[64];
      std::snprintf(state, sizeof state, "[%.2f,%.2f,%.2f]", x(0), x(1), x(2));
      std::printf(
          "%7.4f %26s %4d %5s %10.4g %10.4g %10.4g %10.4g %10.4g %10.5g %10.5g %8.3f%s\n", heading, state,
          alm.iterations, alm.status == SolverStatus::kOk ? "eta" : "H", alm.lambda,
          exact.status == SolverStatus::kLambdaAtInfinity ? std::numeric_limits<double>::infinity() : exact.lambda,
          alm.u.norm(), exact.u.norm(), du, alm_worst, exact.cost, 100 * gap, alm.clamped ? " clamped" : "");
    }
  }
  std::printf("worst relative cost gap %.4g %%, worst |u_alm - u_exact| %.4g\n", 100 * worst_gap, worst_du);
  // Also at x(0): the structured and nominal solutions, for the record.
  const Prediction<2, double> p0 = ExampleOnePrediction(M_PI / 2);
  const StateVector<double> x0(-0.1, -0.2, 0.2);
  const SolverResult<2, double> structured = SolveStructured(p0, x0);
  const SolverResult<2, double> nominal = SolveNominal(p0, x0);
  const SolverResult<2, double> alm0 = SolveAlm(p0, x0);
  const SolverResult<2, double> exact0 = SolveExact(p0, x0);
  std::printf("x(0) at phi_d = pi/2: f = %.6g, lambda_low = %.6g\n", p0.f, p0.lambda_low);
  std::printf("  u_alm        = [% .6g, % .6g]\n  u_exact      = [% .6g, % .6g] (status %d)\n", alm0.u(0), alm0.u(1),
              exact0.u(0), exact0.u(1), int(exact0.status));
  std::printf("  u_structured = [% .6g, % .6g]\n  u_nominal    = [% .6g, % .6g]\n", structured.u(0), structured.u(1),
              nominal.u(0), nominal.u(1));
  std::cout << std::flush;
}

}  // namespace
}  // namespace almmpc
