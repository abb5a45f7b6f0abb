// LMI (19) solved with Ipopt: certificates, the meaning of the LMI (inequality (20)),
// rotational equivariance, objectives' relations, and the multiplier extension.
#include "offline/lmi/lmi_solver.h"
#include "offline/tables/scenario_lmi.h"

#include <iostream>
#include <random>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <catch2/catch.hpp>

#include "test_paths.h"

namespace almmpc {
namespace {

// The analytic center is the minimiser of a strictly convex barrier found to a scaled Newton
// decrement < 1e-3 and then polished by Ipopt's own convergence; its entries are O(0.01..1),
// and in tests it is reproduced to far better than this.
constexpr double kCenterTolerance = 1e-8;
// M(x) evaluated from the affine data and from the closed form: the same products summed in
// another order, on entries of magnitude ≤ ~100 (W̄, S̄ of Example 1): rounding ≲ 1e-13.
constexpr double kEvaluationTolerance = 1e-11;

LmiSolution Solve(const Scenario& s, const OperatingPoint<double>& op, LmiObjective objective, Multiplier multiplier,
                  BarrierSolver& solver, const LmiVariables* warm = nullptr) {
  LmiParameters p = LmiParametersFromScenario(s);
  p.multiplier = multiplier;
  LmiOptions o;
  o.objective = objective;
  o.margin = s.lmi.margin;
  return SolveLmi(AssembleLmi(p, op), o, solver, warm);
}

Eigen::Matrix3d Rotation(double angle) {
  Eigen::Matrix3d p = Eigen::Matrix3d::Identity();
  p(0, 0) = std::cos(angle), p(0, 1) = -std::sin(angle), p(1, 0) = std::sin(angle), p(1, 1) = std::cos(angle);
  return p;
}

}  // namespace

TEST_CASE("feasible solutions carry an independent certificate and satisfy inequality (20)", "[lmi][ipopt]") {
  const Scenario s = LoadScenario(test::Example1());
  const LmiParameters p = LmiParametersFromScenario(s);
  BarrierSolver solver;
  std::mt19937 rng(20);
  std::uniform_real_distribution<double> u(-1, 1);
  for (double phi : {0.0, 1.0, 2.5, 4.0, 5.9}) {
    const OperatingPoint<double> op = s.DefaultOperatingPoint(phi);
    const LmiSolution sol = Solve(s, op, LmiObjective::kAnalyticCenter, Multiplier::kIdentity, solver);
    REQUIRE(sol.status == LmiStatus::kFeasible);
    CHECK(sol.max_eig <= -s.lmi.margin);
    // The certificate, recomputed on the other path: the affine data the solver was given
    // (not the closed-form LmiMatrix that produced sol.max_eig), at the packed solution.
    const LmiProblem problem = AssembleLmi(p, op);
    const Eigen::MatrixXd m = problem.lmi.Evaluate(PackLmiVariables(sol.variables, Multiplier::kIdentity));
    REQUIRE(m.rows() == kLmiSize);
    CHECK((m - m.transpose()).cwiseAbs().maxCoeff() == 0.0);
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(m, Eigen::EigenvaluesOnly);
    // The two evaluations differ by the order of the same floating-point sums: entries are at
    // most ~100, so they agree to ~1e-13, far inside the certified margin.
    CHECK(std::abs(eig.eigenvalues().maxCoeff() - sol.max_eig) < kEvaluationTolerance);
    // −M − margin·I ≻ 0 without any eigenvalue: its Cholesky factorisation exists.
    const Eigen::MatrixXd slack = -m - s.lmi.margin * Eigen::MatrixXd::Identity(kLmiSize, kLmiSize);
    CHECK(Eigen::LLT<Eigen::MatrixXd>(slack).info() == Eigen::Success);
    CHECK(sol.alpha_u > 0);
    CHECK(sol.alpha_u < 1);
    CHECK((sol.W * sol.variables.Wbar - Eigen::Matrix3d::Identity()).norm() < 1e-10);
    CHECK((sol.K * sol.variables.Wbar - sol.variables.Sbar).norm() < 1e-10);
    // (20): for u = K x and any quantisation perturbation Ŝ = E K with ‖E‖₂² ≤ τ = Δ²/(α M²),
    //   W − Q₁ − KᵀQ₂K − (A + γ̄B(K+Ŝ))ᵀW(A + γ̄B(K+Ŝ)) − γ̄(1−γ̄)(B(K+Ŝ))ᵀW B(K+Ŝ) ⪰ 0.
    const Eigen::Matrix3d a = ErrorModelA(op, p.vehicle);
    const Eigen::Matrix<double, 3, 2> b = ErrorModelB(op, p.vehicle);
    const Eigen::Matrix3d q1 = Eigen::Vector3d(p.q1[0], p.q1[1], p.q1[2]).asDiagonal();
    const Eigen::Matrix2d q2 = Eigen::Vector2d(p.q2[0], p.q2[1]).asDiagonal();
    const double g = p.gamma_bar;
    for (int trial = 0; trial < 200; ++trial) {
      Eigen::Matrix2d e;
      e << u(rng), u(rng), u(rng), u(rng);
      const double norm = e.jacobiSvd().singularValues()(0);
      e *= std::sqrt(sol.tau) * (trial == 0 ? 0.0 : (trial % 2 ? 1.0 : std::abs(u(rng)))) / norm;
      const Eigen::Matrix<double, 2, 3> kq = sol.K + e * sol.K;
      const Eigen::Matrix3d closed = a + g * b * kq;
      const Eigen::Matrix3d lhs = sol.W - q1 - sol.K.transpose() * q2 * sol.K - closed.transpose() * sol.W * closed -
                                  g * (1 - g) * (b * kq).transpose() * sol.W * (b * kq);
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(0.5 * (lhs + lhs.transpose()));
      // Rounding in W (entries up to ~100) allows a tiny negative eigenvalue only.
      CHECK(es.eigenvalues().minCoeff() >= -1e-9);
    }
  }
}

TEST_CASE("the analytic center is rotation-equivariant: Wbar(phi+theta) = P Wbar(phi) P^T", "[lmi][ipopt]") {
  const Scenario s = LoadScenario(test::Example1());
  BarrierSolver solver;
  const OperatingPoint<double> base = s.DefaultOperatingPoint(0.3);
  const LmiSolution at_base = Solve(s, base, LmiObjective::kAnalyticCenter, Multiplier::kIdentity, solver);
  REQUIRE(at_base.status == LmiStatus::kFeasible);
  for (double theta : {0.4, 1.7, 3.0, -2.2}) {
    OperatingPoint<double> op = base;
    op.heading_rad += theta;
    const LmiSolution rotated = Solve(s, op, LmiObjective::kAnalyticCenter, Multiplier::kIdentity, solver);
    REQUIRE(rotated.status == LmiStatus::kFeasible);
    const Eigen::Matrix3d r = Rotation(theta);
    const double w_error = (rotated.variables.Wbar - r * at_base.variables.Wbar * r.transpose()).cwiseAbs().maxCoeff();
    const double s_error = (rotated.variables.Sbar - at_base.variables.Sbar * r.transpose()).cwiseAbs().maxCoeff();
    std::cout << "equivariance theta=" << theta << ": max |Wbar error| = " << w_error
              << ", max |Sbar error| = " << s_error << "\n";
    CHECK(w_error < kCenterTolerance);
    CHECK(s_error < kCenterTolerance);
    CHECK(std::abs(rotated.variables.nu - at_base.variables.nu) < kCenterTolerance * at_base.variables.nu);
  }
}

TEST_CASE("a warm start reaches the same analytic center as a cold start", "[lmi][ipopt]") {
  const Scenario s = LoadScenario(test::Example1());
  BarrierSolver solver;
  const OperatingPoint<double> op0 = s.DefaultOperatingPoint(1.0), op1 = s.DefaultOperatingPoint(1.0 + 2 * M_PI / 72);
  const LmiSolution first = Solve(s, op0, LmiObjective::kAnalyticCenter, Multiplier::kIdentity, solver);
  const LmiSolution cold = Solve(s, op1, LmiObjective::kAnalyticCenter, Multiplier::kIdentity, solver);
  // The grid driver warm-starts from the neighbour rotated by the heading step (exact for
  // this Q₁, see the equivariance test).
  const LmiVariables start = RotateLmiVariables(first.variables, op1.heading_rad - op0.heading_rad);
  const LmiSolution warm = Solve(s, op1, LmiObjective::kAnalyticCenter, Multiplier::kIdentity, solver, &start);
  REQUIRE(cold.status == LmiStatus::kFeasible);
  REQUIRE(warm.status == LmiStatus::kFeasible);
  CHECK(warm.warm_started);
  CHECK_FALSE(cold.warm_started);
  CHECK((warm.variables.Wbar - cold.variables.Wbar).cwiseAbs().maxCoeff() < kCenterTolerance);
  CHECK((warm.variables.Sbar - cold.variables.Sbar).cwiseAbs().maxCoeff() < kCenterTolerance);
  std::cout << "Ipopt iterations at one point: cold " << cold.iterations << ", warm " << warm.iterations << "\n";
  CHECK(warm.iterations < cold.iterations);
}

TEST_CASE("objectives are consistent: max-margin minimises max_eig, min-alpha minimises alpha_u", "[lmi][ipopt]") {
  const Scenario s = LoadScenario(test::Example1());
  BarrierSolver solver;
  for (Multiplier multiplier : {Multiplier::kIdentity, Multiplier::kScalar}) {
    const OperatingPoint<double> op = s.DefaultOperatingPoint(2.0);
    const LmiSolution center = Solve(s, op, LmiObjective::kAnalyticCenter, multiplier, solver);
    const LmiSolution margin = Solve(s, op, LmiObjective::kMaxMargin, multiplier, solver);
    const LmiSolution alpha = Solve(s, op, LmiObjective::kMinAlpha, multiplier, solver);
    REQUIRE(center.status == LmiStatus::kFeasible);
    REQUIRE(margin.status == LmiStatus::kFeasible);
    REQUIRE(alpha.status == LmiStatus::kFeasible);
    CHECK(margin.max_eig < center.max_eig);
    CHECK(alpha.alpha_u < center.alpha_u);
    CHECK(margin.max_eig == Approx(margin.objective_value).epsilon(1e-9));
    // min-alpha pushes the LMI to its certified boundary −margin.
    CHECK(alpha.max_eig <= -s.lmi.margin);
    std::cout << ToString(multiplier) << ": max-margin t* = " << margin.max_eig << ", min alpha_u = " << alpha.alpha_u
              << ", analytic center: max_eig = " << center.max_eig << ", alpha_u = " << center.alpha_u << "\n";
  }
}

TEST_CASE("Example 2's steering range: identity infeasible at |delta_d| = 1.0 rad, scalar feasible", "[lmi][ipopt]") {
  const Scenario s = LoadScenario(test::Example2());
  BarrierSolver solver;
  for (double steer : {-1.0, 1.0}) {
    for (double speed : {0.08, 0.2}) {
      const OperatingPoint<double> op{0.5, speed, steer};
      const LmiSolution identity = Solve(s, op, LmiObjective::kAnalyticCenter, Multiplier::kIdentity, solver);
      const LmiSolution scalar = Solve(s, op, LmiObjective::kAnalyticCenter, Multiplier::kScalar, solver);
      CHECK(identity.status == LmiStatus::kInfeasible);
      CHECK(identity.max_eig > -s.lmi.margin);
      // An infeasible point is never returned as a solution.
      CHECK(identity.W.isZero(0));
      CHECK(identity.K.isZero(0));
      CHECK(scalar.status == LmiStatus::kFeasible);
      CHECK(scalar.max_eig <= -s.lmi.margin);
      // The identity multiplier's max-margin optimum is positive there: infeasible for every margin.
      const LmiSolution proof = Solve(s, op, LmiObjective::kMaxMargin, Multiplier::kIdentity, solver);
      CHECK(proof.objective_value > 0);
    }
  }
}

TEST_CASE("the figure-eight reference: speed, heading and steering against finite differences", "[model]") {
  const Scenario s = LoadScenario(test::Example2());
  const Reference<double>& ref = s.reference;
  const double l = s.vehicle.wheelbase_m;
  constexpr double kStep = 1e-5;  // central differences: error O(h²) ~ 1e-10 on O(1) signals
  double min_speed = 1e9, max_speed = 0, max_steer = 0;
  for (double t = 0.05; t < 130; t += 0.37) {
    const auto s0 = ref.Sample(t, l), sm = ref.Sample(t - kStep, l), sp = ref.Sample(t + kStep, l);
    const double xd = (sp.x_m - sm.x_m) / (2 * kStep), yd = (sp.y_m - sm.y_m) / (2 * kStep);
    const double xdd = (sp.x_m - 2 * s0.x_m + sm.x_m) / (kStep * kStep);
    const double ydd = (sp.y_m - 2 * s0.y_m + sm.y_m) / (kStep * kStep);
    CHECK(s0.speed_mps == Approx(std::hypot(xd, yd)).epsilon(1e-8));
    CHECK(std::abs(WrapAngle(s0.heading_rad - std::atan2(yd, xd))) < 1e-8);
    // Unwrapped: continuous in time.
    CHECK(std::abs(sp.heading_rad - sm.heading_rad) < 1e-3);
    CHECK((sp.heading_rad - sm.heading_rad) / (2 * kStep) == Approx(s0.heading_rate_radps).margin(1e-5));
    const double kappa = (xd * ydd - yd * xdd) / std::pow(std::hypot(xd, yd), 3);
    CHECK(s0.curvature_per_m == Approx(kappa).margin(1e-3));
    CHECK(s0.steer_rad == Approx(std::atan(l * s0.curvature_per_m)).epsilon(1e-14));
    min_speed = std::min(min_speed, s0.speed_mps);
    max_speed = std::max(max_speed, s0.speed_mps);
    max_steer = std::max(max_steer, std::abs(s0.steer_rad));
  }
  std::cout << "figure-eight: speed in [" << min_speed << ", " << max_speed << "] m/s, |steer| up to " << max_steer
            << " rad\n";
  // docs/design.md §2: v_d runs between about 0.07 and 0.224 m/s, not the 0.2 m/s the paper states.
  CHECK(min_speed > 0.069);
  CHECK(max_speed < 0.2237);
  CHECK(max_speed > 0.22);
  // The scenario's grid covers the reference.
  CHECK(s.grid.speed_mps->min <= min_speed);
  CHECK(s.grid.speed_mps->max >= max_speed);
  CHECK(s.grid.steer_rad->max >= max_steer);
}

TEST_CASE(
    "input units: LMI (19) posed in u' = D^-1 u certifies (20) in u for the quantiser on u', and only D's "
    "ratio matters",
    "[lmi][ipopt][units]") {
  const Scenario s = LoadScenario(test::SourcePath("configs/car-loop.json"));
  BarrierSolver solver;
  const OperatingPoint<double> op{0.4, 10.0, 0.05};
  LmiParameters p = LmiParametersFromScenario(s);
  LmiOptions o;
  o.margin = s.lmi.margin;
  p.input_units = {1.0, 0.316};
  const LmiSolution a = SolveLmi(AssembleLmi(p, op), o, solver, nullptr);
  LmiParameters p3 = p;
  p3.input_units = {10.0, 3.16};  // the same ratio, ten times the scale
  const LmiSolution b = SolveLmi(AssembleLmi(p3, op), o, solver, nullptr);
  REQUIRE(a.status == LmiStatus::kFeasible);
  REQUIRE(b.status == LmiStatus::kFeasible);
  CHECK((a.W - b.W).norm() <= 1e-6 * a.W.norm());
  CHECK(std::abs(a.alpha_u - b.alpha_u) <= 1e-6);
  CHECK((a.K - 10.0 * b.K).norm() <= 1e-6 * a.K.norm());  // K′ = D⁻¹K
  // (20) in physical units: K = D K′, and the quantiser on u′ errs by ê with ‖ê‖ ≤ √τ‖K′x‖, so
  // Ŝ = D E K′ with ‖E‖₂ ≤ √τ; B and Q2 are the physical ones.
  const Eigen::Matrix2d d = Eigen::Vector2d(p.input_units[0], p.input_units[1]).asDiagonal();
  const Eigen::Matrix<double, 2, 3> k = d * a.K;
  const Eigen::Matrix3d am = ErrorModelA(op, p.vehicle);
  const Eigen::Matrix<double, 3, 2> bm = ErrorModelB(op, p.vehicle);
  const Eigen::Matrix3d q1 = Eigen::Vector3d(p.q1[0], p.q1[1], p.q1[2]).asDiagonal();
  const Eigen::Matrix2d q2 = Eigen::Vector2d(p.q2[0], p.q2[1]).asDiagonal();
  const double g = p.gamma_bar;
  std::mt19937 rng(21);
  std::uniform_real_distribution<double> u(-1, 1);
  double worst = 0;
  for (int trial = 0; trial < 200; ++trial) {
    Eigen::Matrix2d e;
    e << u(rng), u(rng), u(rng), u(rng);
    e *= std::sqrt(a.tau) * (trial == 0 ? 0.0 : (trial % 2 ? 1.0 : std::abs(u(rng)))) /
         e.jacobiSvd().singularValues()(0);
    const Eigen::Matrix<double, 2, 3> kq = k + d * e * a.K;
    const Eigen::Matrix3d closed = am + g * bm * kq;
    const Eigen::Matrix3d lhs = a.W - q1 - k.transpose() * q2 * k - closed.transpose() * a.W * closed -
                                g * (1 - g) * (bm * kq).transpose() * a.W * (bm * kq);
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(0.5 * (lhs + lhs.transpose()));
    worst = std::min(worst, es.eigenvalues().minCoeff());
  }
  CHECK(worst >= -1e-9);
}

}  // namespace almmpc
