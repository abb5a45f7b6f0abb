// Input limits inside the solvers: the active-set QP against an enumeration of active sets written
// here, each solver against a reference built from that enumeration, and the controller's
// transmitted input against the limits over random states.
#include "online/input_limits.h"

#include <catch2/catch.hpp>

#include <algorithm>
#include <functional>
#include <iostream>
#include <random>
#include <vector>

#include "online/active_set_qp.h"
#include "online/controller.h"
#include "online/minmax.h"
#include "tests/online/test_support.h"

namespace almmpc {
namespace {

using test::DrawLimits;
using test::Mat;
using test::RandomLimits;
using test::Vec;

// Agreement required of a constrained solution with the enumeration (docs/tracking.md).
constexpr double kAgreement = 1e-7;
// Slack allowed on a limit: the QP holds active rows to rounding of terms of size ~1.
constexpr double kLimitSlack = 1e-9;

/// The dense rows of `c`: C (m×n) and b, c_iᵀU ≥ b_i.
template <int P>
void DenseRows(const InputConstraints<P, double>& c, Mat* rows, Vec* bounds) {
  constexpr int kN = kInputDim * P;
  rows->setZero(c.count, kN);
  bounds->resize(c.count);
  for (int i = 0; i < c.count; ++i) {
    Vec e = Vec::Zero(kN);
    c.AddRow(i, 1.0, e);
    rows->row(i) = e.transpose();
    (*bounds)(i) = c.rows[i].bound;
  }
}

/// min ½UᵀGU + aᵀU s.t. CU ≥ b (G positive definite) by enumerating every active set of at most n
/// rows: the KKT point of the equality problem that is primal feasible with multipliers ≥ 0 is the
/// unique minimiser. Each set is solved in range-space form, U = U₀ + G⁻¹C_sᵀμ with
/// (C_s G⁻¹ C_sᵀ) μ = b_s − C_s U₀, U₀ = −G⁻¹a: near the pole of ω(λ), and in the λ trap, G has
/// entries of 10⁹ beside 1 and the full KKT matrix looks singular to a pivoting LU. The candidate
/// kept is the one with the smallest KKT violation (primal relative to |b| and |U|, dual relative
/// to |μ|), the lower value among those within rounding; it must be a KKT point to 1e-6.
Vec EnumerateQp(const Mat& g, const Vec& a, const Mat& c, const Vec& b) {
  const int n = static_cast<int>(g.rows()), m = static_cast<int>(c.rows());
  const Eigen::LLT<Mat> g_llt(g);
  REQUIRE(g_llt.info() == Eigen::Success);
  const Vec u0 = g_llt.solve(-a);
  std::vector<int> subset;
  Vec best;
  double best_violation = std::numeric_limits<double>::infinity();
  double best_value = std::numeric_limits<double>::infinity();
  std::function<void(int)> visit = [&](int start) {
    const int q = static_cast<int>(subset.size());
    Mat cs(q, n);
    Vec bs(q);
    for (int k = 0; k < q; ++k) cs.row(k) = c.row(subset[k]), bs(k) = b(subset[k]);
    Vec u = u0, mu = Vec::Zero(q);
    bool solved = true;
    if (q > 0) {  // (no solve with an empty right-hand side: Eigen reads its null buffer)
      const Mat g_inv_cst = g_llt.solve(cs.transpose());  // n×q
      const Eigen::FullPivLU<Mat> lu(cs * g_inv_cst);
      solved = lu.isInvertible();
      if (solved) {
        mu = lu.solve(bs - cs * u0);
        u = u0 + g_inv_cst * mu;
      }
    }
    if (solved) {
      const double primal =
          m == 0 ? 0.0 : -(c * u - b).minCoeff() / (1 + b.cwiseAbs().maxCoeff() + u.cwiseAbs().maxCoeff());
      const double dual = q == 0 ? 0.0 : -mu.minCoeff() / (1 + mu.cwiseAbs().maxCoeff());
      const double violation = std::max({0.0, primal, dual}) <= 1e-12 ? 0.0 : std::max(primal, dual);
      const double value = 0.5 * u.dot(g * u) + a.dot(u);
      if (violation < best_violation || (violation == best_violation && value < best_value))
        best = u, best_value = value, best_violation = violation;
    }
    if (q == n) return;
    for (int i = start; i < m; ++i) {
      subset.push_back(i);
      visit(i + 1);
      subset.pop_back();
    }
  };
  visit(0);
  REQUIRE(best.size() == n);
  REQUIRE(best_violation <= 1e-6);
  return best;
}

TEST_CASE("active-set QP equals the enumeration of active sets and meets KKT", "[limits]") {
  std::mt19937_64 rng(20261215);
  std::normal_distribution<double> normal(0.0, 1.0);
  constexpr int kP = 2, kN = 4;
  int constrained = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const RandomLimits r = DrawLimits(rng);
    const InputConstraints<kP, double> rows =
        MakeInputConstraints<kP, double>(r.limits, r.speed_mps, r.steer_rad, 0.05, r.previous_steer_rad);
    Mat m = Mat::Random(kN, kN);
    const Mat g = m * m.transpose() + 0.1 * Mat::Identity(kN, kN);
    Vec a(kN);
    for (int i = 0; i < kN; ++i) a(i) = 3 * normal(rng);
    const Eigen::LLT<Eigen::Matrix4d> llt{Eigen::Matrix4d(g)};
    Eigen::Vector4d u = -llt.solve(Eigen::Vector4d(a));
    const QpResult<kN, double> qp = RefineWithConstraints<kN, double>(
        rows, [&](Eigen::Vector4d& v) { llt.solveInPlace(v); }, &u);
    REQUIRE(QpSolved(qp.status));
    constrained += qp.status == QpStatus::kSolved;
    Mat c;
    Vec b;
    DenseRows(rows, &c, &b);
    const Vec reference = EnumerateQp(g, a, c, b);
    REQUIRE(reference.size() == kN);
    CHECK((Vec(u) - reference).norm() <= kAgreement * (1 + reference.norm()));
    // KKT: Gu + a = Σ μ_i c_i, μ ≥ 0, active rows tight, all rows met.
    Vec stationarity = g * Vec(u) + a;
    for (int k = 0; k < qp.active_count; ++k) {
      CHECK(qp.multipliers[k] >= 0);
      stationarity -= qp.multipliers[k] * c.row(qp.active[k]).transpose();
      CHECK(std::abs(c.row(qp.active[k]).dot(Vec(u)) - b(qp.active[k])) <= kLimitSlack);
    }
    CHECK(stationarity.norm() <= 1e-9 * (1 + a.norm()));
    CHECK(rows.MaxViolation(u) <= kLimitSlack);
  }
  // The draw makes most problems constrained, so the comparison is not of unconstrained minima.
  CHECK(constrained > 150);
}

/// Example 1's prediction at heading φ with a Riccati W: the data of every solver below.
Prediction<2, double> ExamplePrediction(double heading_rad, double speed_mps, double steer_rad) {
  VehicleParams<double> vehicle{2.7, 0.05};
  const OperatingPoint<double> op{heading_rad, speed_mps, steer_rad};
  const StateMatrix<double> a = ErrorModelA(op, vehicle);
  const InputMatrix<double> b = ErrorModelB(op, vehicle);
  PredictionWeights<double> w;
  w.Q1 = Eigen::Vector3d(1, 1, 1).asDiagonal();
  w.Q2 = Eigen::Vector2d(0.1, 1).asDiagonal();
  w.W = test::SolveRiccati(a, b, w.Q1, w.Q2).W;
  w.alpha_u = 0.6;
  return MakePrediction<2, double>(a, b, w);
}

/// The constrained minimiser of L(·, λ) at λ = λ_low + offset for the exact problem, from the
/// explicit matrices: M = Q + λf²I + FᵀωF, a = FᵀωΦx, by enumeration.
Vec ExactAtLambda(const Prediction<2, double>& p, const Vec& phi_x, double offset, const Mat& c, const Vec& b,
                  double* value, double* slope) {
  const double lambda = p.lambda_low + offset, f2 = p.f * p.f;
  const Mat omega = Mat(p.OmegaAtOffset(offset));
  const Mat f = Mat(p.F);
  const Mat m = Mat(p.Q) + lambda * f2 * Mat::Identity(4, 4) + f.transpose() * omega * f;
  const Vec u = EnumerateQp(m, f.transpose() * omega * phi_x, c, b);
  const Vec bvec = phi_x + f * u;
  const Vec y = Vec(p.WorstCaseYAtOffset(offset, StackedState<2, double>(bvec)));
  *value = bvec.dot(omega * bvec) + lambda * f2 * u.squaredNorm() + u.dot(Mat(p.Q) * u);
  *slope = f2 * u.squaredNorm() - y.squaredNorm();
  return u;
}

TEST_CASE("constrained solvers equal references built from the enumeration", "[limits]") {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  int limited_alm = 0, limited_exact = 0;
  for (int trial = 0; trial < 40; ++trial) {
    RandomLimits r = DrawLimits(rng);
    r.steer_rad = 0.5 * unit(rng) * r.limits.steer_max_rad;
    const Prediction<2, double> p = ExamplePrediction(3.0 * unit(rng), r.speed_mps, r.steer_rad);
    REQUIRE(p.valid);
    const StateVector<double> x(0.5 * unit(rng), 0.5 * unit(rng), 0.2 * unit(rng));
    const InputConstraints<2, double> rows =
        MakeInputConstraints<2, double>(r.limits, r.speed_mps, r.steer_rad, 0.05, r.previous_steer_rad);
    Mat c;
    Vec b;
    DenseRows(rows, &c, &b);
    INFO("trial " << trial);
    const Vec phi_x = Mat(p.Phi) * Vec(x);
    const Mat f = Mat(p.F);

    // Every solver on every trial (no SECTION: Catch2 runs a section inside a loop on its first
    // pass only).
    {  // nominal
      INFO("solver: nominal");
      const SolverResult<2, double> s = SolveNominal(p, x, &rows);
      REQUIRE(IsUsable(s.status));
      const Mat qw = p.gamma_bar * Mat(p.Qw);
      const Vec ref = EnumerateQp(Mat(p.Q) + f.transpose() * qw * f, f.transpose() * qw * phi_x, c, b);
      CHECK((Vec(s.U) - ref).norm() <= kAgreement * (1 + ref.norm()));
    }
    {  // alm: Algorithm 1 with each (36) solved by enumeration
      INFO("solver: alm");
      const AlmOptions<double> options;
      const SolverResult<2, double> s = SolveAlm(p, x, options, &rows);
      REQUIRE(IsUsable(s.status));
      // The loop of Algorithm 1 (faithful mode, no safeguard triggered here), from the paper's text.
      const double f2 = p.f * p.f;
      double offset = p.lambda_low * options.lambda_start_offset, sigma = options.sigma0, constraint = 0;
      double previous = std::numeric_limits<double>::infinity();
      Vec u;
      int h = 1;
      for (;; ++h) {
        const double lambda = p.lambda_low + offset;
        double reg = lambda - sigma * constraint;
        const Mat omega = Mat(p.OmegaAtOffset(offset));
        Mat m = Mat(p.Q) + reg * f2 * Mat::Identity(4, 4) + f.transpose() * omega * f;
        if (Eigen::LLT<Mat>(m).info() != Eigen::Success) {  // the safeguard: regulariser 0
          reg = 0;
          m = Mat(p.Q) + f.transpose() * omega * f;
        }
        u = EnumerateQp(m, f.transpose() * omega * phi_x, c, b);
        const Vec bvec = phi_x + f * u;
        const double cost = f2 * reg * u.squaredNorm() + u.dot(Mat(p.Q) * u) + bvec.dot(omega * bvec);
        if (previous - cost < options.eta || h == options.max_iterations) break;
        const Vec y = Vec(p.WorstCaseYAtOffset(offset, StackedState<2, double>(bvec)));
        constraint = y.squaredNorm() - f2 * u.squaredNorm();
        offset = std::max(offset + sigma * constraint, p.lambda_low * options.lambda_start_offset);
        sigma *= options.rho;
        previous = cost;
      }
      CHECK(s.iterations == h);
      CHECK((Vec(s.U) - u).norm() <= kAgreement * (1 + u.norm()));
      limited_alm += s.limits_active != kLimitNone;
    }
    {  // exact: min over λ of the enumerated L(λ)
      INFO("solver: exact");
      const SolverResult<2, double> s = SolveExact(p, x, ExactOptions<double>{}, &rows);
      REQUIRE(IsUsable(s.status));
      CHECK(rows.MaxViolation(s.U) <= kLimitSlack);
      if (s.status == SolverStatus::kLambdaAtInfinity) {
        CHECK(s.U.isZero(0));
        CHECK(rows.AdmitsZero());
      } else {
        // L is unimodal in λ: its slope at λ* changes sign (to the search's tolerance), and the
        // enumerated U(λ*) equals the solver's.
        double value, slope_lo, slope_hi;
        const double offset = s.lambda - p.lambda_low;
        const Vec ref = ExactAtLambda(p, phi_x, offset, c, b, &value, &slope_lo);
        CHECK((Vec(s.U) - ref).norm() <= 1e-6 * (1 + ref.norm()));
        ExactAtLambda(p, phi_x, offset * 0.99, c, b, &value, &slope_lo);
        ExactAtLambda(p, phi_x, offset * 1.01, c, b, &value, &slope_hi);
        if (s.status == SolverStatus::kOk) {
          CHECK(slope_lo <= 1e-9 * (1 + std::abs(value)));
          CHECK(slope_hi >= -1e-9 * (1 + std::abs(value)));
        }
      }
      limited_exact += s.limits_active != kLimitNone;
    }
    {  // structured meets every row
      INFO("solver: structured");
      const SolverResult<2, double> s = SolveStructured(p, x, ExactOptions<double>{}, &rows);
      REQUIRE(IsUsable(s.status));
      CHECK(rows.MaxViolation(s.U) <= kLimitSlack);
    }
  }
  // The comparison is of constrained solves: on many trials a limit holds with equality.
  CHECK(limited_alm >= 5);
  CHECK(limited_exact >= 5);
}

TEST_CASE("structured solver: the constrained U minimises its worst-case cost over feasible points", "[limits]") {
  // Independent of the λ reformulation: J(U) = max_{‖Û‖≤g‖U‖} γ̄‖b + FÛ‖²_{Q_w} + (1−γ̄)‖Φx‖² + ‖U‖²_Q
  // by the trust-region reference; the solver's U is no worse than feasible points around it.
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  for (int trial = 0; trial < 20; ++trial) {
    RandomLimits r = DrawLimits(rng);
    r.steer_rad = 0.3 * unit(rng) * r.limits.steer_max_rad;
    const Prediction<2, double> p = ExamplePrediction(3.0 * unit(rng), r.speed_mps, r.steer_rad);
    const StateVector<double> x(0.5 * unit(rng), 0.5 * unit(rng), 0.2 * unit(rng));
    const InputConstraints<2, double> rows =
        MakeInputConstraints<2, double>(r.limits, r.speed_mps, r.steer_rad, 0.05, r.previous_steer_rad);
    const SolverResult<2, double> s = SolveStructured(p, x, ExactOptions<double>{}, &rows);
    REQUIRE(IsUsable(s.status));
    const Mat f = Mat(p.F), qw = Mat(p.Qw);
    const Vec phi_x = Mat(p.Phi) * Vec(x);
    const test::TrustRegionMax inner(p.gamma_bar * f.transpose() * qw * f);
    auto worst = [&](const Vec& u) {
      const Vec bvec = phi_x + f * u;
      return inner(p.gamma_bar * f.transpose() * qw * bvec, p.gamma_bar * bvec.dot(qw * bvec), p.g * u.norm()) +
             (1 - p.gamma_bar) * phi_x.dot(qw * phi_x) + u.dot(Mat(p.Q) * u);
    };
    const double best = worst(Vec(s.U));
    for (int k = 0; k < 200; ++k) {
      Vec d = Vec::Random(4) * 1e-3 * (1 + s.U.norm());
      const StackedInput<2, double> candidate = s.U + StackedInput<2, double>(d);
      if (rows.MaxViolation(candidate) > 0) continue;
      CHECK(worst(Vec(candidate)) >= best - 1e-9 * (1 + std::abs(best)));
    }
  }
}

TEST_CASE("controller: no limit broken over 1000 random states and seeds, every solver", "[limits][controller]") {
  constexpr SolverKind kSolvers[] = {SolverKind::kAlm, SolverKind::kExact, SolverKind::kStructured,
                                     SolverKind::kNominal};
  std::mt19937_64 rng(1000);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  ControllerConfig<double> config;
  config.vehicle = {2.7, 0.05};
  config.q1_diag = {1, 1, 1};
  config.q2_diag = {0.1, 1};
  int active = 0, projected = 0;
  for (int trial = 0; trial < 1000; ++trial) {
    const RandomLimits r = DrawLimits(rng);
    config.limits = r.limits;
    config.solver = kSolvers[trial % 4];
    const OperatingPoint<double> op{3.0 * unit(rng), r.speed_mps, r.steer_rad};
    ReferenceSample<double> ref;
    ref.heading_rad = op.heading_rad;
    ref.speed_mps = op.speed_mps;
    ref.steer_rad = op.steer_rad;
    ScheduleEntry<double> entry;
    const test::RiccatiSolution riccati =
        test::SolveRiccati(ErrorModelA(op, config.vehicle), ErrorModelB(op, config.vehicle),
                           config.q1_diag.asDiagonal(), config.q2_diag.asDiagonal());
    entry.W = riccati.W;
    entry.K = riccati.K;
    entry.alpha_u = 0.6;
    test::StubSchedule schedule(entry);
    Controller<2, double> controller(config, schedule);
    REQUIRE(controller.config_valid());
    const StateVector<double> x(2 * unit(rng), 2 * unit(rng), 0.5 * unit(rng));
    const bool measured = trial % 10 != 0;  // dropouts too
    const StepResult<2, double> step = controller.Step(ref, x, measured, r.previous_steer_rad);
    INFO("trial " << trial << " solver " << SolverName(config.solver));
    const double v = op.speed_mps + step.u_quantized(0), delta = op.steer_rad + step.u_quantized(1);
    CHECK(std::abs(delta) <= r.limits.steer_max_rad + kLimitSlack);
    CHECK(v >= r.limits.speed_min_mps - kLimitSlack);
    CHECK(v <= r.limits.speed_max_mps + kLimitSlack);
    if (r.limits.HasSteerRate())
      CHECK(std::abs(delta - r.previous_steer_rad) <= r.limits.steer_rate_max_radps * 0.05 + kLimitSlack);
    if (step.status == StepStatus::kOk) {
      // The solver's own sequence meets every limit over the horizon (no clipping of its output).
      const InputConstraints<2, double> rows =
          MakeInputConstraints<2, double>(r.limits, op.speed_mps, op.steer_rad, 0.05, r.previous_steer_rad);
      CHECK(rows.MaxViolation(step.U) <= kLimitSlack);
    }
    active += step.limits_active != kLimitNone;
    projected += step.projected;
  }
  // The draw is meant to exercise the limits: most steps touch one.
  CHECK(active > 300);
  INFO("projected " << projected);
}

TEST_CASE("Algorithm 1 with an active steering limit: the lambda trap, and the solvers that avoid it", "[limits]") {
  // Car scale (l = 2.7 m, T = 0.05 s, v = 10 m/s), |δ| ≤ 0.1 rad with δ_d = 0.11 beyond it: U = 0
  // is infeasible and the limit is active (docs/controller.md §9, the trap). The faithful
  // Algorithm 1's first update throws λ far past λ* and U to the smallest feasible correction;
  // newton finds exact's λ* and U; the bracketed Algorithm 1 stays near λ*. The worst-case cost of
  // each U is evaluated by the independent trust-region reference.
  const Prediction<2, double> p = ExamplePrediction(0.3, 10.0, 0.11);
  InputLimits<double> limits;
  limits.steer_max_rad = 0.1;
  limits.steer_rate_max_radps = 0.5;
  limits.speed_min_mps = 8;
  limits.speed_max_mps = 12;
  const InputConstraints<2, double> rows = MakeInputConstraints<2, double>(limits, 10.0, 0.11, 0.05, 0.09);
  const StateVector<double> x(1.0, -1.0, 0.3);
  AlmOptions<double> bracket_options;
  bracket_options.safeguard = AlmSafeguard::kBracket;
  const SolverResult<2, double> alm = SolveAlm(p, x, AlmOptions<double>{}, &rows);
  const SolverResult<2, double> bracket = SolveAlm(p, x, bracket_options, &rows);
  const SolverResult<2, double> exact = SolveExact(p, x, ExactOptions<double>{}, &rows);
  const SolverResult<2, double> newton = SolveNewton(p, x, NewtonOptions<double>{}, &rows);
  const test::ReferenceProblem reference = test::MakeReferenceProblem(p, x);
  const double worst_alm = test::WorstCaseCost(reference, Vec(alm.U));
  const double worst_bracket = test::WorstCaseCost(reference, Vec(bracket.U));
  const double worst_exact = test::WorstCaseCost(reference, Vec(exact.U));
  std::cout << "active steering limit: lambda alm " << alm.lambda << " (" << alm.iterations << " iterations), bracket "
            << bracket.lambda << ", exact " << exact.lambda << ", newton " << newton.lambda << "; |U| alm "
            << alm.U.norm() << ", exact " << exact.U.norm() << "; worst-case cost alm " << worst_alm << ", bracket "
            << worst_bracket << ", exact " << worst_exact << "\n";
  for (const SolverResult<2, double>* s : {&alm, &bracket, &exact, &newton}) {
    REQUIRE(IsUsable(s->status));
    CHECK(rows.MaxViolation(s->U) <= kLimitSlack);
    CHECK((s->limits_active & kLimitSteer) != 0);
  }
  // The trap, as the paper's algorithm has it: λ beyond 10⁶ λ_low, U shrunk to the smallest
  // feasible correction, and a worse worst case than exact's (by 0.46 % here: the cost is flat).
  CHECK(alm.lambda > 1e6 * p.lambda_low);
  CHECK(Vec(alm.U).norm() < 0.1 * Vec(exact.U).norm());
  CHECK(worst_alm > worst_exact * 1.001);
  // newton: exact's answer.
  CHECK(newton.lambda == Approx(exact.lambda).epsilon(1e-6));
  CHECK((Vec(newton.U) - Vec(exact.U)).norm() <= 1e-6 * (1 + Vec(exact.U).norm()));
  // bracket: not trapped, and no worse than the faithful loop on the true worst case.
  CHECK(bracket.lambda < 1e3 * exact.lambda);
  CHECK(worst_bracket <= worst_alm);
  CHECK(worst_bracket >= worst_exact * (1 - 1e-9));  // nothing beats the exact min-max
}

TEST_CASE("no limits: every solver's result is unchanged bit for bit", "[limits]") {
  const Prediction<2, double> p = ExamplePrediction(0.7, 10.0, 0.05);
  const StateVector<double> x(0.3, -0.2, 0.05);
  const InputConstraints<2, double> none =
      MakeInputConstraints<2, double>(InputLimits<double>{}, 10.0, 0.05, 0.05, 0.0);
  REQUIRE(none.Empty());
  for (SolverKind kind : {SolverKind::kAlm, SolverKind::kExact, SolverKind::kStructured, SolverKind::kNominal}) {
    const SolverResult<2, double> plain = SolveMinMax(kind, p, x);
    const SolverResult<2, double> with = SolveMinMax(kind, p, x, MinMaxOptions<double>{}, &none);
    CHECK(plain.U == with.U);
    CHECK(plain.cost == with.cost);
    CHECK(plain.iterations == with.iterations);
  }
}

}  // namespace
}  // namespace almmpc
