// almmpc tests — the runtime-horizon paths: ‖F‖₂ by Lanczos against an SVD of the formed F, the
// dense path against the fixed-size SolveAlm, the sparse KKT path and the Riccati path against the
// dense path (the same U to 1e-9), and HorizonController's statuses and path choice.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <catch2/catch.hpp>

#include "Example1CircleTable.hpp"
#include "horizon/horizon_controller.h"
#include "online/alm_solver.h"
#include "online/generated_schedule.h"

namespace almmpc {
namespace {

struct Case {
  StateMatrix<double> A;
  InputMatrix<double> B;
  PredictionWeights<double> weights;
  StateVector<double> x;
};

// Operating points around Example 1 and Example 2, a random SPD W and a random state.
Case RandomCase(std::mt19937& rng) {
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  const OperatingPoint<double> op{3.2 * unit(rng), 0.25 + 0.2 * unit(rng), 0.9 * unit(rng)};
  const VehicleParams<double> vehicle{};
  Case c;
  c.A = ErrorModelA(op, vehicle);
  c.B = ErrorModelB(op, vehicle);
  c.weights.Q1 = StateMatrix<double>::Identity() * 2.0;
  c.weights.Q2 = InputWeight<double>::Identity() * 0.05;
  StateMatrix<double> m;
  for (int i = 0; i < 9; ++i) m(i) = unit(rng);
  c.weights.W = m * m.transpose() + StateMatrix<double>::Identity() * (2.0 + 2.0 * (unit(rng) + 1.0));
  c.weights.alpha_u = 0.5 + 0.3 * (unit(rng) + 1.0) / 2.0;
  c.x = StateVector<double>(0.3 * unit(rng), 0.3 * unit(rng), 0.5 * unit(rng));
  return c;
}

Eigen::MatrixXd FormF(const Case& c, int p) {
  const PredictionOperator<double> op{&c.A, &c.B, p};
  Eigen::MatrixXd f(kStateDim * (p + 1), kInputDim * p);
  Eigen::VectorXd e(kInputDim * p), z(kStateDim * (p + 1));
  for (int j = 0; j < kInputDim * p; ++j) {
    e.setZero();
    e(j) = 1.0;
    op.Apply(e, z);
    f.col(j) = z;
  }
  return f;
}

TEST_CASE("Lanczos gives ||F||_2 of the formed F, and F^T by the adjoint recursion", "[horizon][norm]") {
  std::mt19937 rng(3);
  double worst = 0, worst_adjoint = 0;
  int most_steps = 0;
  for (int p : {1, 2, 3, 4, 8, 16, 32, 64, 128}) {
    for (int trial = 0; trial < 4; ++trial) {
      const Case c = RandomCase(rng);
      const Eigen::MatrixXd f = FormF(c, p);
      const double svd = Eigen::JacobiSVD<Eigen::MatrixXd>(f).singularValues()(0);
      NormEstimator<double> norm(p);
      int steps = 0;
      const double lanczos = norm.Compute(c.A, c.B, &steps);
      worst = std::max(worst, std::abs(lanczos - svd) / svd);
      most_steps = std::max(most_steps, steps);
      // Fᵀ z by the recursion against the formed F.
      Eigen::VectorXd z = Eigen::VectorXd::Random(kStateDim * (p + 1)), v(kInputDim * p);
      const PredictionOperator<double> op{&c.A, &c.B, p};
      op.ApplyTranspose(z, v);
      worst_adjoint = std::max(worst_adjoint, (v - f.transpose() * z).norm() / (f.norm() * z.norm()));
    }
  }
  std::printf(
      "||F||_2: Lanczos against SVD, worst relative error %.3g over p = 1..128 (at most %d steps); "
      "F^T z recursion error %.3g\n",
      worst, most_steps, worst_adjoint);
  CHECK(worst < 1e-12);
  CHECK(worst_adjoint < 1e-14);
}

// |u − reference| / |reference|, with a floor under the reference's norm for U = 0.
double RelativeDifference(const Eigen::VectorXd& u, const Eigen::VectorXd& reference) {
  return (u - reference).norm() / std::max(1e-12, reference.norm());
}

// The fixed-size SolveAlm<P> against DenseHorizonAlm at horizon P.
template <int P>
void CompareFixedAndDense(std::mt19937& rng, double* worst_u, int* iteration_mismatches) {
  for (int trial = 0; trial < 10; ++trial) {
    const Case c = RandomCase(rng);
    const Prediction<P, double> prediction = MakePrediction<P, double>(c.A, c.B, c.weights);
    const SolverResult<P, double> fixed = SolveAlm(prediction, c.x, AlmOptions<double>{});
    NormEstimator<double> norm(P);
    const HorizonModel<double> model = MakeHorizonModel(c.A, c.B, c.weights, norm, P);
    REQUIRE(model.valid);
    CHECK(std::abs(model.f - prediction.f) <= 1e-12 * prediction.f);
    CHECK(model.lambda_low == Approx(prediction.lambda_low).epsilon(1e-14));
    DenseHorizonAlm<double> dense(P);
    const HorizonSolve<double> solve = dense.Solve(model, c.x, AlmOptions<double>{});
    REQUIRE(IsUsable(solve.status));
    REQUIRE(IsUsable(fixed.status));
    *worst_u = std::max(*worst_u, RelativeDifference(dense.U(), fixed.U));
    if (solve.iterations != fixed.iterations) ++*iteration_mismatches;
    CHECK(solve.cost == Approx(fixed.cost).epsilon(1e-9));
  }
}

TEST_CASE("the dense runtime-horizon path equals the fixed-size condensed path", "[horizon][dense]") {
  std::mt19937 rng(5);
  double worst = 0;
  int mismatches = 0;
  CompareFixedAndDense<1>(rng, &worst, &mismatches);
  CompareFixedAndDense<2>(rng, &worst, &mismatches);
  CompareFixedAndDense<4>(rng, &worst, &mismatches);
  CompareFixedAndDense<8>(rng, &worst, &mismatches);
  std::printf(
      "dense runtime vs fixed-size SolveAlm, P = 1, 2, 4, 8 (40 cases): worst relative |dU| %.3g, "
      "%d iteration-count mismatches\n",
      worst, mismatches);
  CHECK(worst < 1e-9);
  CHECK(mismatches == 0);
}

// Algorithm 1 on `kernel` against the dense path on the same model and state: the same status,
// iterations, safeguard and cost (to 1e-9); returns the dense solve, and in *relative_du the
// relative difference of the two U.
template <typename Kernel>
HorizonSolve<double> CompareAlmWithDense(DenseHorizonAlm<double>& dense, Kernel& kernel,
                                         const HorizonModel<double>& model, const StateVector<double>& x,
                                         double* relative_du) {
  const HorizonSolve<double> d = dense.Solve(model, x, AlmOptions<double>{});
  const HorizonSolve<double> k = kernel.Solve(model, x, AlmOptions<double>{});
  REQUIRE(IsUsable(d.status));
  REQUIRE(k.status == d.status);
  CHECK(k.iterations == d.iterations);
  CHECK(k.clamped == d.clamped);
  CHECK(k.cost == Approx(d.cost).epsilon(1e-9));
  *relative_du = RelativeDifference(kernel.U(), dense.U());
  return d;
}

TEST_CASE("the sparse KKT path gives the dense path's U to 1e-9", "[horizon][sparse]") {
  std::mt19937 rng(7);
  for (int p : {1, 2, 4, 8, 16, 32, 64, 128}) {
    DenseHorizonAlm<double> dense(p);
    SparseHorizonAlm sparse(p);
    NormEstimator<double> norm(p);
    double worst = 0;
    int clamped = 0;
    const int trials = p >= 64 ? 3 : 8;
    for (int trial = 0; trial < trials; ++trial) {
      const Case c = RandomCase(rng);
      const HorizonModel<double> model = MakeHorizonModel(c.A, c.B, c.weights, norm, p);
      REQUIRE(model.valid);
      double du = 0;
      const HorizonSolve<double> d = CompareAlmWithDense(dense, sparse, model, c.x, &du);
      worst = std::max(worst, du);
      clamped += d.clamped ? 1 : 0;
    }
    std::printf(
        "p = %3d: sparse vs dense worst relative |dU| %.3g over %d states (%d with a safeguard), "
        "L nonzeros %d\n",
        p, worst, trials, clamped, sparse.FactorNonzeros());
    CHECK(worst < 1e-9);
  }
}

// The Riccati recursion against the dense Cholesky of (36) and the sparse KKT system: Algorithm 1
// (every iteration from λ_low(1 + 1e-6), next to the pole, where ω(λ) ~ 1e6 γ̄Q_w) and `newton`,
// on held and stage-varying models (each stage's A, B at another operating point).
TEST_CASE("the Riccati path gives the dense path's U to 1e-9, for Algorithm 1 and newton, held and along stages",
          "[horizon][riccati]") {
  std::mt19937 rng(17);
  for (int p : {1, 2, 4, 8, 16, 32, 64, 128}) {
    DenseHorizonAlm<double> dense(p);
    SparseHorizonAlm sparse(p);
    RiccatiHorizonAlm riccati(p);
    NormEstimator<double> norm(p);
    double worst_alm = 0, worst_newton = 0, worst_sparse = 0;
    int compared = 0;
    const int trials = p >= 64 ? 3 : 8;
    std::vector<StateMatrix<double>> stage_a(p);
    std::vector<InputMatrix<double>> stage_b(p);
    for (int trial = 0; trial < trials; ++trial) {
      const Case c = RandomCase(rng);
      const bool along = trial % 2 == 1;
      for (int i = 0; i < p; ++i) {
        const Case stage = RandomCase(rng);
        stage_a[i] = i == 0 ? c.A : stage.A;
        stage_b[i] = i == 0 ? c.B : stage.B;
      }
      const HorizonModel<double> model =
          along ? MakeHorizonModel(c.A, c.B, c.weights, norm, p, stage_a.data(), stage_b.data())
                : MakeHorizonModel(c.A, c.B, c.weights, norm, p);
      REQUIRE(model.valid);
      double du = 0;
      CompareAlmWithDense(dense, riccati, model, c.x, &du);
      worst_alm = std::max(worst_alm, du);
      const HorizonSolve<double> dn = dense.SolveSecant(model, c.x, NewtonOptions<double>{});
      const HorizonSolve<double> rn = riccati.SolveSecant(model, c.x, NewtonOptions<double>{});
      const HorizonSolve<double> sn = sparse.SolveSecant(model, c.x, NewtonOptions<double>{});
      REQUIRE(rn.status == dn.status);
      REQUIRE(sn.status == dn.status);
      CHECK(rn.cost == Approx(dn.cost).epsilon(1e-9));
      if (dn.status == SolverStatus::kOk) {
        worst_newton = std::max(worst_newton, RelativeDifference(riccati.U(), dense.U()));
        worst_sparse = std::max(worst_sparse, RelativeDifference(riccati.U(), sparse.U()));
        ++compared;
      }
    }
    std::printf(
        "p = %3d: Riccati vs dense worst relative |dU| %.3g (Algorithm 1, %d states), %.3g (newton, %d at a finite "
        "lambda); vs sparse (newton) %.3g\n",
        p, worst_alm, trials, worst_newton, compared, worst_sparse);
    CHECK(worst_alm < 1e-9);
    // newton's answer is its last step to first order (U to about 1e-7 of λ*'s step, docs/controller.md §9):
    // two factorisations can take another number of evaluations.
    CHECK(worst_newton < 1e-6);
    CHECK(worst_sparse < 1e-6);
  }
}

// A singular or indefinite (36) is reported by Factor, as the dense Cholesky reports it: with the
// diagonal d = −(smallest eigenvalue of Q2) − 1 the input blocks are indefinite and M is not
// positive definite when ω is small (λ far above λ_low).
TEST_CASE("the Riccati path's Factor refuses an indefinite (36) where the dense Cholesky does", "[horizon][riccati]") {
  std::mt19937 rng(23);
  int refused = 0, agreed = 0;
  for (int p : {1, 3, 8, 20}) {
    DenseHorizonAlm<double> dense(p);
    RiccatiHorizonAlm riccati(p);
    NormEstimator<double> norm(p);
    for (int trial = 0; trial < 10; ++trial) {
      const Case c = RandomCase(rng);
      const HorizonModel<double> model = MakeHorizonModel(c.A, c.B, c.weights, norm, p);
      REQUIRE(model.valid);
      dense.SolveSecant(model, c.x, NewtonOptions<double>{});  // binds and prepares both kernels
      riccati.SolveSecant(model, c.x, NewtonOptions<double>{});
      for (double diagonal : {-0.2, -0.06, -0.04, 0.0, 1.0}) {
        for (double ratio : {1e-4, 1.0, 1e4}) {
          const double offset = ratio * model.lambda_low;
          const bool d = dense.Factor(offset, diagonal), r = riccati.Factor(offset, diagonal);
          agreed += d == r;
          refused += !r;
          CHECK(d == r);
        }
      }
    }
  }
  std::printf("Riccati Factor against the dense Cholesky: %d agreements, %d refused\n", agreed, refused);
  CHECK(refused > 20);
}

// L'(λ) = f²‖U‖² − ‖Y‖² and ‖U‖² of a kernel at λ_low + offset, with the QP's active set (sorted).
struct KernelPoint {
  double slope{0}, u2{0};
  std::vector<int> active;
};
template <typename Kernel>
bool KernelAt(Kernel& kernel, const HorizonModel<double>& model, const HorizonLimits* limits, double offset,
              KernelPoint* point) {
  const double f2 = model.f * model.f;
  if (!kernel.Factor(offset, (model.lambda_low + offset) * f2) || !kernel.Solve()) return false;
  double y2 = 0;
  kernel.StateCost(offset, &y2);
  point->u2 = kernel.InputSquaredNorm();
  point->slope = f2 * point->u2 - y2;
  point->active.clear();
  if (limits != nullptr)
    point->active.assign(limits->last().active.begin(), limits->last().active.begin() + limits->last().active_count);
  std::sort(point->active.begin(), point->active.end());
  return true;
}

// The Newton step of `newton` on HorizonController (horizon/horizon_secant.h) takes ψ' from the
// kernels' Derivatives: L'' and d‖U‖²/dλ, the limits' active set held. Against central differences
// of L' and ‖U‖² (step 1e-5 of the offset) where the active set is the same at the three points;
// with limits, some of the compared points have active rows (the projection is exercised).
TEST_CASE("the runtime-horizon kernels' L'' and d|U|^2/dlambda match central differences, with and without limits",
          "[horizon][newton]") {
  std::mt19937 rng(29);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  for (int p : {3, 8, 20}) {
    DenseHorizonAlm<double> dense(p);
    SparseHorizonAlm sparse(p);
    RiccatiHorizonAlm riccati(p);
    NormEstimator<double> norm(p);
    HorizonLimits limits(p);
    double worst_dense = 0, worst_sparse = 0, worst_riccati = 0;
    int compared = 0, with_active = 0;  // with_active: some rows active, not every input pinned
    double pinned_rate = 0;             // |d|U|^2/dlambda| t / |U|^2 where every input is pinned
    for (int trial = 0; trial < 12; ++trial) {
      const Case c = RandomCase(rng);
      const HorizonModel<double> model = MakeHorizonModel(c.A, c.B, c.weights, norm, p);
      REQUIRE(model.valid);
      const bool limited = trial % 2 == 1;
      if (limited) {
        InputLimits<double> l;
        l.steer_max_rad = 1.0;
        l.steer_rate_max_radps = 0.2 + 0.2 * (unit(rng) + 1.0);
        l.speed_min_mps = 0.05;
        l.speed_max_mps = 0.3 + 0.1 * unit(rng);
        const Eigen::VectorXd speeds = Eigen::VectorXd::Constant(p, 0.25), steers = Eigen::VectorXd::Constant(p, 0.3);
        limits.BeginStep(l, speeds, steers, 0.1, 0.3 + 0.02 * unit(rng));
      }
      HorizonLimits* rows = limited ? &limits : nullptr;
      // Binds and prepares both kernels for this model and state.
      dense.SolveSecant(model, c.x, NewtonOptions<double>{}, rows);
      sparse.SolveSecant(model, c.x, NewtonOptions<double>{}, rows);
      riccati.SolveSecant(model, c.x, NewtonOptions<double>{}, rows);
      const double f2 = model.f * model.f;
      for (double ratio : {1e-3, 1e-1, 1.0, 10.0}) {
        const double t = ratio * model.lambda_low, h = 1e-5 * t;
        auto check = [&](auto& kernel, double* worst) {
          KernelPoint minus, plus, at;
          REQUIRE(KernelAt(kernel, model, rows, t - h, &minus));
          REQUIRE(KernelAt(kernel, model, rows, t + h, &plus));
          REQUIRE(KernelAt(kernel, model, rows, t, &at));
          double curvature = 0, u2_rate = 0;
          REQUIRE(kernel.Derivatives(f2, t, &curvature, &u2_rate));
          if (minus.active != at.active || plus.active != at.active) return false;  // a kink of ψ
          const double fd_curvature = (plus.slope - minus.slope) / (2 * h);
          *worst = std::max(*worst, std::abs(curvature - fd_curvature) / std::max(std::abs(fd_curvature), 1e-300));
          if (static_cast<int>(at.active.size()) == kInputDim * p) {
            // Every input pinned by the rows: U does not move, and the differences are rounding.
            pinned_rate = std::max(pinned_rate, std::abs(u2_rate) * t / at.u2);
          } else {
            const double fd_u2 = (plus.u2 - minus.u2) / (2 * h);
            *worst = std::max(*worst, std::abs(u2_rate - fd_u2) / std::max(std::abs(fd_u2), 1e-300));
            with_active += !at.active.empty();
          }
          return true;
        };
        compared += check(dense, &worst_dense);
        compared += check(sparse, &worst_sparse);
        compared += check(riccati, &worst_riccati);
      }
    }
    std::printf(
        "p = %2d: L'' and d|U|^2/dlambda against central differences at %d points (%d with some rows active): "
        "worst relative error dense %.3g, sparse %.3g, Riccati %.3g; every input pinned: relative d|U|^2/dlambda "
        "%.3g\n",
        p, compared, with_active, worst_dense, worst_sparse, worst_riccati, pinned_rate);
    CHECK(compared >= 90);
    CHECK(with_active >= 5);
    CHECK(pinned_rate < 1e-9);
    CHECK(worst_dense < 1e-4);
    CHECK(worst_sparse < 1e-4);
    CHECK(worst_riccati < 1e-4);
  }
}

TEST_CASE("HorizonController chooses the path by p and keeps the statuses of Controller", "[horizon][controller]") {
  GeneratedSchedule<Example1CircleTable> schedule;
  ControllerConfig<double> config;
  REQUIRE(HorizonController(config, schedule, 4).path() == HorizonPath::kDense);
  REQUIRE(HorizonController(config, schedule, HorizonController::kRiccatiFrom).path() == HorizonPath::kRiccati);
  REQUIRE(HorizonController(config, schedule, 4, HorizonPath::kSparse).path() == HorizonPath::kSparse);
  REQUIRE(HorizonController(config, schedule, 4).ok());
  REQUIRE(HorizonController(config, schedule, HorizonController::kMaxHorizon).status() == HorizonControllerStatus::kOk);
  // Out of range: constructed without throwing or allocating, and refuses every step.
  for (int p : {0, -3, HorizonController::kMaxHorizon + 1}) {
    HorizonController out_of_range(config, schedule, p);
    CHECK_FALSE(out_of_range.ok());
    CHECK(out_of_range.status() == HorizonControllerStatus::kHorizonOutOfRange);
    CHECK(std::string(HorizonControllerStatusName(out_of_range.status())) == "horizon-out-of-range");
    CHECK(out_of_range.Sequence().size() == 0);
    const HorizonStepResult r = out_of_range.Step(Reference<double>{}.Sample(1.0, config.vehicle.wheelbase_m),
                                                  StateVector<double>(0.1, -0.05, 0.2), true);
    CHECK(r.status == StepStatus::kInvalidConfig);
    CHECK(r.u.isZero(0.0));
  }

  const Reference<double> circle;
  const ReferenceSample<double> ref = circle.Sample(1.0, config.vehicle.wheelbase_m);
  const StateVector<double> x(0.1, -0.05, 0.2);
  // At p = 2 both paths give Controller<2>'s input.
  Controller<2, double> fixed(config, schedule);
  const StepResult<2, double> expected = fixed.Step(ref, x, true);
  REQUIRE(expected.status == StepStatus::kOk);
  for (HorizonPath path : {HorizonPath::kDense, HorizonPath::kSparse, HorizonPath::kRiccati}) {
    HorizonController controller(config, schedule, 2, path);
    const HorizonStepResult r = controller.Step(ref, x, true);
    REQUIRE(r.status == StepStatus::kOk);
    CHECK((r.u - expected.u).norm() <= 1e-9 * expected.u.norm());
    CHECK((controller.Sequence() - expected.U).norm() <= 1e-9 * expected.U.norm());
    CHECK((r.u_quantized - expected.u_quantized).norm() <= 1e-9 * (1.0 + expected.u_quantized.norm()));
    CHECK(r.solver.iterations == expected.solver.iterations);
  }
  HorizonController controller(config, schedule, 32);
  CHECK(controller.Step(ref, x, false).status == StepStatus::kMeasurementDropout);
  const StateVector<double> nan_x(std::nan(""), 0.0, 0.0);
  const HorizonStepResult bad = controller.Step(ref, nan_x, true);
  CHECK(bad.status == StepStatus::kNonFiniteError);
  CHECK(bad.u.isZero(0.0));
  const HorizonStepResult zero = controller.Step(ref, StateVector<double>::Zero(), true);
  CHECK(zero.status == StepStatus::kOk);
  CHECK(zero.u.isZero(0.0));
  ControllerConfig<double> exact = config;
  exact.solver = SolverKind::kExact;
  HorizonController refused(exact, schedule, 8);
  CHECK_FALSE(refused.config_valid());
  CHECK(refused.status() == HorizonControllerStatus::kInvalidConfig);
  CHECK(refused.Step(ref, x, true).status == StepStatus::kInvalidConfig);
  // The slip observer runs on the fixed-size controller only.
  ControllerConfig<double> observing = config;
  observing.observer.enabled = true;
  REQUIRE(observing.IsValid());
  HorizonController no_observer(observing, schedule, 8);
  CHECK(no_observer.status() == HorizonControllerStatus::kInvalidConfig);
  CHECK(no_observer.Step(ref, x, true).status == StepStatus::kInvalidConfig);
  // A huge state: the step stays finite (a solve or a fallback, never NaN).
  const HorizonStepResult huge = controller.Step(ref, StateVector<double>(1e300, -1e300, 1e300), true);
  CHECK(std::isfinite(huge.u(0)));
  CHECK(std::isfinite(huge.u(1)));
  CHECK(std::isfinite(huge.u_quantized(0)));
}

}  // namespace
}  // namespace almmpc
