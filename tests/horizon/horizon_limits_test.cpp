// almmpc tests — the limits on a horizon chosen at run time: HorizonLimits' QP against its KKT
// conditions and against the fixed-size RefineWithConstraints, its warm start (the same answer,
// fewer changes), and HorizonController with limits against Controller<P> and across its paths.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <vector>

#include <Eigen/Dense>
#include <catch2/catch.hpp>

#include "Example1CircleTable.hpp"
#include "horizon/horizon_controller.h"
#include "online/active_set_qp.h"
#include "online/generated_schedule.h"

namespace almmpc {
namespace {

struct QpCase {
  Eigen::MatrixXd G;
  Eigen::VectorXd a;
  InputLimits<double> limits;
  Eigen::VectorXd speeds, steers;
  double previous_steer_rad;
};

// A random SPD G of a (36) scale, a gradient that asks for more than the limits allow, and car
// limits about per-stage reference inputs that vary along the horizon.
QpCase RandomQp(std::mt19937_64& rng, int p) {
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  const int n = kInputDim * p;
  QpCase c;
  Eigen::MatrixXd m(n, n);
  for (int i = 0; i < n * n; ++i) m(i) = unit(rng);
  c.G = m * m.transpose() + Eigen::MatrixXd::Identity(n, n) * (0.05 + 0.5 * (unit(rng) + 1.0));
  c.a = Eigen::VectorXd(n);
  for (int i = 0; i < n; ++i) c.a(i) = 2.0 * unit(rng);
  c.limits.steer_max_rad = 0.2 + 0.3 * (unit(rng) + 1.0);
  c.limits.steer_rate_max_radps = 0.3 + 0.5 * (unit(rng) + 1.0);
  c.limits.speed_min_mps = 8.0;
  c.limits.speed_max_mps = 12.0;
  c.speeds = Eigen::VectorXd(p);
  c.steers = Eigen::VectorXd(p);
  const double steer0 = 0.3 * unit(rng), steer_rate = 0.02 * unit(rng);
  for (int i = 0; i < p; ++i) {
    c.speeds(i) = 10.0 + 0.5 * unit(rng);
    c.steers(i) = steer0 + steer_rate * i;
  }
  c.previous_steer_rad = unit(rng) < -0.8 ? std::numeric_limits<double>::quiet_NaN() : steer0 + 0.05 * unit(rng);
  return c;
}

// The KKT residuals of U, μ for min ½UᵀGU + aᵀU over rows c_iᵀU ≥ b_i: stationarity (relative to
// the gradient's size), primal infeasibility, the smallest multiplier and complementarity.
struct Kkt {
  double stationarity, infeasibility, min_multiplier, complementarity;
};
template <typename Rows, typename Active, typename Multipliers>
Kkt KktOf(const Rows& rows, const Eigen::MatrixXd& G, const Eigen::VectorXd& a, const Eigen::VectorXd& u,
          const Active& active, const Multipliers& mu, int q) {
  Eigen::VectorXd grad = G * u + a;
  Kkt k{0, rows.MaxViolation(u), 0, 0};
  for (int j = 0; j < q; ++j) {
    rows.AddRow(active[j], -mu[j], grad);
    k.min_multiplier = std::min(k.min_multiplier, static_cast<double>(mu[j]));
    k.complementarity = std::max(k.complementarity, std::abs(rows.rows[active[j]].bound - rows.Apply(active[j], u)));
  }
  k.stationarity = grad.lpNorm<Eigen::Infinity>() / (1.0 + a.lpNorm<Eigen::Infinity>());
  return k;
}

TEST_CASE("HorizonLimits solves the QP over the limits: KKT holds, cold and warm", "[horizon][limits][qp]") {
  std::mt19937_64 rng(21);
  for (int p : {1, 3, 8, 20, 40, 60}) {
    HorizonLimits limits(p);
    double worst_stationarity = 0, worst_infeasibility = 0, worst_complementarity = 0, lowest_mu = 0;
    int active_cases = 0, cold_changes = 0, warm_changes = 0, warm_started = 0;
    const int trials = p <= 8 ? 200 : 40;
    for (int t = 0; t < trials; ++t) {
      const QpCase c = RandomQp(rng, p);
      const Eigen::LLT<Eigen::MatrixXd> llt(c.G);
      auto solve_g = [&](Eigen::VectorXd& v) { v = llt.solve(v).eval(); };
      // A new step with the last step's rows dropped: a cold start, then the same rows again with a
      // perturbed gradient (the next λ of an ALM loop): a warm start.
      HorizonLimits fresh(p);
      fresh.BeginStep(c.limits, c.speeds, c.steers, 0.05, c.previous_steer_rad);
      for (int pass = 0; pass < 2; ++pass) {
        const Eigen::VectorXd a = pass == 0 ? c.a : Eigen::VectorXd(c.a * 1.1 + Eigen::VectorXd::Constant(2 * p, 0.01));
        Eigen::VectorXd u = -llt.solve(a);
        const HorizonQpResult& r = fresh.Refine(solve_g, &u);
        REQUIRE(QpSolved(r.status));
        const Kkt k = KktOf(fresh.rows(), c.G, a, u, r.active, r.multipliers, r.active_count);
        worst_stationarity = std::max(worst_stationarity, k.stationarity);
        worst_infeasibility = std::max(worst_infeasibility, k.infeasibility);
        worst_complementarity = std::max(worst_complementarity, k.complementarity);
        lowest_mu = std::min(lowest_mu, k.min_multiplier);
        if (r.active_count > 0) ++active_cases;
        (pass == 0 ? cold_changes : warm_changes) += r.iterations + r.warm_rows;
        if (pass == 1 && r.warm_rows > 0) ++warm_started;
        if (pass == 0) CHECK(r.warm_rows == 0);
      }
      // The same QP through the long-lived solver (its warm start is whatever the last case left).
      limits.BeginStep(c.limits, c.speeds, c.steers, 0.05, c.previous_steer_rad);
      Eigen::VectorXd u = -llt.solve(c.a);
      const HorizonQpResult& r = limits.Refine(solve_g, &u);
      REQUIRE(QpSolved(r.status));
      const Kkt k = KktOf(limits.rows(), c.G, c.a, u, r.active, r.multipliers, r.active_count);
      worst_stationarity = std::max(worst_stationarity, k.stationarity);
      worst_infeasibility = std::max(worst_infeasibility, k.infeasibility);
      lowest_mu = std::min(lowest_mu, k.min_multiplier);
    }
    std::printf(
        "HorizonLimits p = %d, %d QPs (%d with active rows): stationarity %.2g, infeasibility %.2g, "
        "complementarity %.2g, lowest mu %.2g; changes cold %d, warm %d (%d warm-started)\n",
        p, 3 * trials, active_cases, worst_stationarity, worst_infeasibility, worst_complementarity, lowest_mu,
        cold_changes, warm_changes, warm_started);
    CHECK(active_cases > trials / 2);  // the cases do exercise the limits
    CHECK(worst_stationarity < 1e-9);
    CHECK(worst_infeasibility < 1e-9);
    CHECK(worst_complementarity < 1e-9);
    CHECK(lowest_mu >= 0.0);
    CHECK(warm_started > 0);
    // From p = 3 on the warm start saves changes; at p = 1 (two rows at most active, nothing to drop
    // on the way) it cannot, and keeping a row that then leaves costs one more.
    if (p >= 3) CHECK(warm_changes < cold_changes);
  }
}

TEST_CASE("HorizonLimits gives the fixed-size RefineWithConstraints' minimiser", "[horizon][limits][qp]") {
  constexpr int P = 4;
  std::mt19937_64 rng(5);
  HorizonLimits limits(P);
  double worst = 0;
  for (int t = 0; t < 300; ++t) {
    const QpCase c = RandomQp(rng, P);
    std::array<double, P> speeds{}, steers{};
    for (int i = 0; i < P; ++i) speeds[i] = c.speeds(i), steers[i] = c.steers(i);
    const InputConstraints<P, double> fixed_rows =
        MakeInputConstraints<P, double>(c.limits, speeds, steers, 0.05, c.previous_steer_rad);
    limits.BeginStep(c.limits, c.speeds, c.steers, 0.05, c.previous_steer_rad);
    REQUIRE(limits.rows().count == fixed_rows.count);
    const Eigen::Matrix<double, 2 * P, 2 * P> g = c.G;
    const Eigen::LLT<Eigen::Matrix<double, 2 * P, 2 * P>> llt(g);
    Eigen::Matrix<double, 2 * P, 1> u_fixed = -llt.solve(Eigen::Matrix<double, 2 * P, 1>(c.a));
    Eigen::VectorXd u = u_fixed;
    const QpResult<2 * P, double> expected = RefineWithConstraints<2 * P, double>(
        fixed_rows, [&](Eigen::Matrix<double, 2 * P, 1>& v) { v = llt.solve(v).eval(); }, &u_fixed);
    const HorizonQpResult& r = limits.Refine([&](Eigen::VectorXd& v) { v = c.G.llt().solve(v).eval(); }, &u);
    REQUIRE(QpSolved(expected.status));
    REQUIRE(QpSolved(r.status));
    worst =
        std::max(worst, (u - Eigen::VectorXd(u_fixed)).lpNorm<Eigen::Infinity>() / (1.0 + u.lpNorm<Eigen::Infinity>()));
  }
  INFO("worst relative |dU| " << worst);
  CHECK(worst < 1e-10);
}

TEST_CASE("HorizonLimits shifts the last step's active set by one stage", "[horizon][limits][qp]") {
  const int p = 10;
  HorizonLimits limits(p);
  InputLimits<double> box;
  box.steer_max_rad = 0.1;
  box.steer_rate_max_radps = 0.5;
  const Eigen::VectorXd speeds = Eigen::VectorXd::Constant(p, 10.0), steers = Eigen::VectorXd::Zero(p);
  const Eigen::MatrixXd G = Eigen::MatrixXd::Identity(2 * p, 2 * p);
  Eigen::VectorXd a = Eigen::VectorXd::Zero(2 * p);
  for (int i = 0; i < p; ++i) a(2 * i + 1) = -1.0;  // every stage asks for steering 1 rad: the box holds it at 0.1
  auto solve_g = [&](Eigen::VectorXd& v) { v = G.llt().solve(v).eval(); };
  limits.BeginStep(box, speeds, steers, 0.05, 0.1);
  Eigen::VectorXd u = -a;
  const int cold = limits.Refine(solve_g, &u).iterations;
  CHECK(u(1) == Approx(0.1));
  CHECK(u(2 * p - 1) == Approx(0.1));
  limits.BeginStep(box, speeds, steers, 0.05, 0.1);  // the next step: the same manoeuvre, one stage on
  u = -a;
  const HorizonQpResult& warm = limits.Refine(solve_g, &u);
  CHECK(QpSolved(warm.status));
  CHECK(warm.warm_rows == p - 1);  // stage 0's row left; stages 1…p−1 came from the last step
  CHECK(warm.iterations < cold);
  CHECK(u(2 * p - 1) == Approx(0.1));
}

ControllerConfig<double> LimitedConfig() {
  ControllerConfig<double> config;  // Example 1: l = 0.2 m, T = 0.1 s, v_d about 0.25 m/s
  config.limits.steer_max_rad = 0.6;
  config.limits.steer_rate_max_radps = 1.0;
  config.limits.speed_min_mps = 0.05;
  config.limits.speed_max_mps = 0.45;
  config.alm.safeguard = AlmSafeguard::kBracket;
  return config;
}

// One random step of Example 1's circle for the HorizonController tests: the reference at t·T, a
// state of the given size (heading twice it), a previous steering off the reference by up to
// 0.3 rad and the p = 4 samples ahead.
struct RandomStep {
  ReferenceSample<double> ref;
  StateVector<double> x;
  double previous = 0;
  std::array<ReferenceSample<double>, 4> preview{};
};

RandomStep DrawStep(const Reference<double>& circle, double wheelbase, int t, double size, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  RandomStep s;
  s.ref = circle.Sample(0.1 * t, wheelbase);
  s.x = StateVector<double>(size * unit(rng), size * unit(rng), 2.0 * size * unit(rng));
  s.previous = s.ref.steer_rad + 0.3 * unit(rng);
  for (int i = 0; i < 4; ++i) s.preview[i] = circle.Sample(0.1 * t + 0.1 * (i + 1), wheelbase);
  return s;
}

TEST_CASE("HorizonController with limits gives Controller<P>'s step, on both paths, held and with preview",
          "[horizon][limits][controller]") {
  GeneratedSchedule<Example1CircleTable> schedule;
  const Reference<double> circle;
  std::mt19937_64 rng(8);
  for (int variant = 0; variant < 4; ++variant) {
    // variant 3: preview with a prediction step of 3 samples (the later stages' models and rate rows)
    const bool first = variant == 1, along = variant >= 2, stepped = variant == 3;
    ControllerConfig<double> config = LimitedConfig();
    config.first_input_uncertainty = first;
    if (stepped) config.prediction_step = 3;
    Controller<4, double> fixed(config, schedule);
    HorizonController dense(config, schedule, 4, HorizonPath::kDense);
    HorizonController sparse(config, schedule, 4, HorizonPath::kSparse);
    REQUIRE(dense.ok());
    REQUIRE(sparse.ok());
    double worst = 0, worst_sparse = 0;
    int limited = 0, projected_mismatch = 0, bifurcations = 0;
    for (int t = 0; t < 200; ++t) {
      const RandomStep step = DrawStep(circle, config.vehicle.wheelbase_m, t, 0.4, rng);
      const ReferenceSample<double>& ref = step.ref;
      const StateVector<double>& x = step.x;
      const double previous = step.previous;
      const ReferenceSample<double>* ahead = along ? step.preview.data() : nullptr;
      const StepResult<4, double> expected = fixed.Step(ref, x, true, previous, true, ahead);
      // Each path solves (36) by another factorisation (the fixed kernel an LDLᵀ, the dense path a
      // Cholesky, the sparse path the KKT system), so their rounding differs by about ε·cond(36)
      // (1e-9…1e-7 here). Algorithm 1's discrete choices (η, the bracket's acceptance) can turn that
      // into another iterate on a rare step, with limits active: the steps are compared where both
      // took the same number of iterations, and the others are counted.
      const HorizonStepResult r = dense.Step(ref, x, true, previous, ahead);
      REQUIRE(r.status == expected.status);
      if (r.solver.iterations == expected.solver.iterations) {
        worst = std::max(worst, (dense.Sequence() - expected.U).lpNorm<Eigen::Infinity>() /
                                    (1.0 + expected.U.lpNorm<Eigen::Infinity>()));
        worst = std::max(worst, (r.u_quantized - expected.u_quantized).lpNorm<Eigen::Infinity>());
        if (r.limits_active != expected.limits_active || r.projected != expected.projected) ++projected_mismatch;
      } else {
        ++bifurcations;
      }
      const HorizonStepResult q = sparse.Step(ref, x, true, previous, ahead);
      REQUIRE(q.status == expected.status);
      if (q.solver.iterations == r.solver.iterations) {
        worst_sparse = std::max(worst_sparse, (sparse.Sequence() - dense.Sequence()).lpNorm<Eigen::Infinity>() /
                                                  (1.0 + dense.Sequence().lpNorm<Eigen::Infinity>()));
      } else {
        ++bifurcations;
      }
      CHECK(sparse.limits()->rows().MaxViolation(sparse.Sequence()) < 1e-9);
      if (expected.limits_active != kLimitNone) ++limited;
    }
    std::printf(
        "HorizonController p = 4 with limits%s against Controller<4>: 200 steps, %d with a limit active, "
        "dense worst |dU| %.3g; sparse against dense worst |dU| %.3g; %d of 400 comparisons on another ALM "
        "path\n",
        first     ? " and first-input uncertainty"
        : stepped ? " and preview at a prediction step of 3"
        : along   ? " and preview"
                  : "",
        limited, worst, worst_sparse, bifurcations);
    CHECK(limited > 50);
    CHECK(worst < 1e-6);
    CHECK(projected_mismatch == 0);
    CHECK(worst_sparse < 1e-5);
    CHECK(bifurcations <= 20);  // 5 % of the 400 comparisons (10 measured in Release)
  }
}

// newton on HorizonController (the bracketed secant of horizon/horizon_secant.h) against
// Controller<4>'s newton (the safeguarded Newton iteration with L'', handing the hard case to the
// scan): both are the minimiser of the same L(λ), so the min-max value agrees to the secant's
// tolerance, and so does the plan.
TEST_CASE("HorizonController newton gives Controller<P> newton's exact multiplier, on both paths",
          "[horizon][limits][newton]") {
  GeneratedSchedule<Example1CircleTable> schedule;
  const Reference<double> circle;
  std::mt19937_64 rng(21);
  for (int variant = 0; variant < 3; ++variant) {
    const bool unlimited = variant == 0, along = variant == 2;
    ControllerConfig<double> config = LimitedConfig();
    if (unlimited) config.limits = InputLimits<double>{};
    config.solver = SolverKind::kNewton;
    Controller<4, double> fixed(config, schedule);
    HorizonController dense(config, schedule, 4, HorizonPath::kDense);
    HorizonController sparse(config, schedule, 4, HorizonPath::kSparse);
    REQUIRE(dense.ok());
    REQUIRE(sparse.ok());
    double worst_cost = 0, worst_u = 0, worst_sparse = 0, worst_hard_cost = 0, worst_hard_u = 0;
    long evaluations = 0, fixed_evaluations = 0;
    int at_infinity = 0, lower_bound = 0, near_pole_outcomes = 0, limited = 0, status_mismatch = 0;
    for (int t = 0; t < 200; ++t) {
      // States near the path (small λ*) and far from it (the limits active, λ* large).
      const RandomStep step = DrawStep(circle, config.vehicle.wheelbase_m, t, t % 2 == 0 ? 0.05 : 0.5, rng);
      const ReferenceSample<double>& ref = step.ref;
      const StateVector<double>& x = step.x;
      const double previous = step.previous;
      const ReferenceSample<double>* ahead = along ? step.preview.data() : nullptr;
      const StepResult<4, double> expected = fixed.Step(ref, x, true, previous, true, ahead);
      const HorizonStepResult r = dense.Step(ref, x, true, previous, ahead);
      const HorizonStepResult q = sparse.Step(ref, x, true, previous, ahead);
      REQUIRE(r.status == expected.status);
      REQUIRE(q.status == expected.status);
      REQUIRE(r.status == StepStatus::kOk);
      // Near the pole (the trust-region hard case): Controller<4> hands the step to the saddle-point
      // scan, exact there, when λ* − λ_low is below 1e-6 λ_low or at the lower bound; the secant
      // stops there with the lowest L its kernel resolves. Compared apart; a minimiser that close
      // to the pole may be the other's lower bound.
      const auto near_pole = [](SolverStatus s) { return s == SolverStatus::kLambdaAtLowerBound; };
      const double low = expected.solver.lambda_lower;
      const bool hard =
          near_pole(expected.solver.status) || near_pole(r.solver.status) || expected.solver.lambda - low < 1e-6 * low;
      const bool both_finite = (expected.solver.status == SolverStatus::kOk || near_pole(expected.solver.status)) &&
                               (r.solver.status == SolverStatus::kOk || near_pole(r.solver.status));
      if (r.solver.status != expected.solver.status) {
        near_pole_outcomes += both_finite;
        status_mismatch += !both_finite;
        if (!both_finite)
          std::printf("  step %d: outcome %s, Controller<4> %s (costs %.17g, %.17g)\n", t,
                      SolverStatusName(r.solver.status), SolverStatusName(expected.solver.status), r.solver.cost,
                      expected.solver.cost);
      }
      const double dcost = std::abs(r.solver.cost - expected.solver.cost) / (1.0 + std::abs(expected.solver.cost));
      const double du =
          (dense.Sequence() - expected.U).lpNorm<Eigen::Infinity>() / (1.0 + expected.U.lpNorm<Eigen::Infinity>());
      double& cost_gap = hard ? worst_hard_cost : worst_cost;
      double& u_gap = hard ? worst_hard_u : worst_u;
      cost_gap = std::max(cost_gap, dcost);
      u_gap = std::max(u_gap, du);
      lower_bound += hard;
      worst_sparse = std::max(worst_sparse, (sparse.Sequence() - dense.Sequence()).lpNorm<Eigen::Infinity>() /
                                                (1.0 + dense.Sequence().lpNorm<Eigen::Infinity>()));
      evaluations += r.solver.iterations;
      fixed_evaluations += expected.solver.iterations;
      at_infinity += expected.solver.status == SolverStatus::kLambdaAtInfinity;
      limited += expected.limits_active != kLimitNone;
    }
    std::printf(
        "HorizonController newton p = 4%s against Controller<4> newton: 200 steps (%d limited, %d at infinity, "
        "%d at or next to the pole, of which %d at the lower bound on one side only, %d other outcomes), worst "
        "relative |dcost| "
        "%.3g, worst |dU| %.3g (next to the pole %.3g, %.3g), sparse against dense %.3g; evaluations %.2f a step "
        "(Controller<4>: %.2f)\n",
        unlimited ? " without limits"
        : along   ? " with limits and preview"
                  : " with limits",
        limited, at_infinity, lower_bound, near_pole_outcomes, status_mismatch, worst_cost, worst_u, worst_hard_cost,
        worst_hard_u, worst_sparse, evaluations / 200.0, fixed_evaluations / 200.0);
    CHECK(worst_cost < 1e-9);
    CHECK(worst_u < 1e-5);
    CHECK(worst_hard_cost < 1e-8);
    CHECK(worst_hard_u < 1e-4);
    CHECK(worst_sparse < 1e-4);
    CHECK(status_mismatch == 0);
    if (!unlimited) CHECK(limited > 20);
  }
}

TEST_CASE("HorizonController with limits: the sparse and the Riccati paths give the dense path's plan at long horizons",
          "[horizon][limits][sparse][riccati]") {
  GeneratedSchedule<Example1CircleTable> schedule;
  const Reference<double> circle;
  std::mt19937_64 rng(13);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  for (int variant = 0; variant < 4; ++variant) {
    ControllerConfig<double> config = LimitedConfig();
    const HorizonPath path = variant % 2 == 0 ? HorizonPath::kSparse : HorizonPath::kRiccati;
    const bool newton = variant >= 2;
    if (newton) config.solver = SolverKind::kNewton;
    for (int p : {12, 24, 40}) {
      for (bool along : {false, true}) {
        HorizonController dense(config, schedule, p, HorizonPath::kDense);
        HorizonController sparse(config, schedule, p, path);
        double worst = 0, worst_violation = 0;
        int limited = 0, bifurcations = 0;
        double previous = 0.0;
        std::vector<ReferenceSample<double>> preview(p);
        for (int t = 0; t < 40; ++t) {
          const ReferenceSample<double> ref = circle.Sample(0.1 * t, config.vehicle.wheelbase_m);
          for (int i = 0; i < p; ++i) preview[i] = circle.Sample(0.1 * (t + i + 1), config.vehicle.wheelbase_m);
          const StateVector<double> x(0.3 * unit(rng), 0.3 * unit(rng), 0.6 * unit(rng));
          const ReferenceSample<double>* ahead = along ? preview.data() : nullptr;
          const HorizonStepResult d = dense.Step(ref, x, true, previous, ahead);
          const HorizonStepResult s = sparse.Step(ref, x, true, previous, ahead);
          REQUIRE(d.status == s.status);
          // Algorithm 1's discrete choices can take another iterate from rounding (compared where both took
          // the same iterations). newton converges to λ* whatever its path there, and its U is compared on
          // every step; a different evaluation count is counted, not bounded.
          const bool same_path = d.solver.iterations == s.solver.iterations;
          if (same_path || newton)
            worst = std::max(worst, (dense.Sequence() - sparse.Sequence()).lpNorm<Eigen::Infinity>() /
                                        (1.0 + dense.Sequence().lpNorm<Eigen::Infinity>()));
          if (!same_path) ++bifurcations;
          worst_violation = std::max(worst_violation, sparse.limits()->rows().MaxViolation(sparse.Sequence()));
          if (s.limits_active != kLimitNone) ++limited;
          // The absolute steering applied: within the steering limit and the rate limit.
          const double applied = ref.steer_rad + s.u_quantized(1);
          CHECK(std::abs(applied) <= config.limits.steer_max_rad + 1e-12);
          CHECK(std::abs(applied - previous) <=
                config.limits.steer_rate_max_radps * config.vehicle.sample_time_s + 1e-12);
          previous = applied;
        }
        std::printf(
            "HorizonController p = %d with limits%s, %s: %s against dense, 40 steps (%d limited), worst |dU| "
            "%.3g (%d steps on another iteration path), worst row violation %.3g\n",
            p, along ? " and preview" : "", SolverName(config.solver), HorizonPathName(path), limited, worst,
            bifurcations, worst_violation);
        CHECK(limited > 10);
        CHECK(worst < 1e-5);
        if (!newton) CHECK(bifurcations <= 2);
        CHECK(worst_violation < 1e-9);
      }
    }
  }
}

// ControllerConfig::join_distance_m: both controllers cap the measured error inside Step (a user who
// embeds Controller<P> gets the cap with the configuration), and the step is the one on the error
// capped beforehand; a negative or NaN distance is an invalid configuration.
TEST_CASE("join_distance_m caps the error inside Step, on Controller<P> and HorizonController", "[join][controller]") {
  GeneratedSchedule<Example1CircleTable> schedule;
  const Reference<double> circle;
  std::mt19937_64 rng(5);
  const double cap = 0.3;
  ControllerConfig<double> plain = LimitedConfig();
  ControllerConfig<double> capped = plain;
  capped.join_distance_m = cap;
  Controller<4, double> fixed(capped, schedule), fixed_plain(plain, schedule);
  HorizonController horizon(capped, schedule, 4), horizon_plain(plain, schedule, 4);
  REQUIRE(horizon.ok());
  int capped_steps = 0;
  for (int t = 0; t < 100; ++t) {
    const RandomStep step = DrawStep(circle, plain.vehicle.wheelbase_m, t, 0.5, rng);
    const StateVector<double> joined = JoinError(step.x, cap);
    if (joined.head<2>().norm() < step.x.head<2>().norm()) ++capped_steps;
    const StepResult<4, double> a = fixed.Step(step.ref, step.x, true, step.previous);
    const StepResult<4, double> b = fixed_plain.Step(step.ref, joined, true, step.previous);
    CHECK(a.status == b.status);
    CHECK(a.U == b.U);
    CHECK(a.u_quantized == b.u_quantized);
    const HorizonStepResult c = horizon.Step(step.ref, step.x, true, step.previous);
    const Eigen::VectorXd sequence = horizon.Sequence();
    const HorizonStepResult d = horizon_plain.Step(step.ref, joined, true, step.previous);
    CHECK(c.status == d.status);
    CHECK(sequence == horizon_plain.Sequence());
    CHECK(c.u_quantized == d.u_quantized);
  }
  CHECK(capped_steps > 50);
  for (const double bad : {-1.0, std::numeric_limits<double>::quiet_NaN()}) {
    ControllerConfig<double> invalid = plain;
    invalid.join_distance_m = bad;
    CHECK_FALSE(invalid.IsValid());
    CHECK(HorizonController(invalid, schedule, 4).status() == HorizonControllerStatus::kInvalidConfig);
    Controller<4, double> refused(invalid, schedule);
    CHECK(
        refused.Step(circle.Sample(0.0, plain.vehicle.wheelbase_m), StateVector<double>(1.0, 0.0, 0.0), true).status ==
        StepStatus::kInvalidConfig);
  }
}

}  // namespace
}  // namespace almmpc
