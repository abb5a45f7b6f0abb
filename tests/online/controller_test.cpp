#include "online/controller.h"

#include <catch2/catch.hpp>

#include <limits>
#include <random>
#include <string>

#include "tests/online/test_support.h"

namespace almmpc {
namespace {

constexpr SolverKind kAllSolvers[] = {SolverKind::kAlm, SolverKind::kExact, SolverKind::kStructured,
                                      SolverKind::kNominal};

/// Example 1 reference (circle r = 0.8 m, v = 0.4 m/s) and a stub schedule with Riccati W, K.
struct ExampleOne {
  ControllerConfig<double> config;
  ReferenceSample<double> ref;
  ScheduleEntry<double> entry;

  explicit ExampleOne(double time_s = 0) {
    Reference<double> circle;
    ref = circle.Sample(time_s, config.vehicle.wheelbase_m);
    const OperatingPoint<double> op = ref.Operating();
    const StateMatrix<double> a = ErrorModelA(op, config.vehicle);
    const InputMatrix<double> b = ErrorModelB(op, config.vehicle);
    const test::RiccatiSolution riccati =
        test::SolveRiccati(a, b, config.q1_diag.asDiagonal(), config.q2_diag.asDiagonal());
    entry.W = riccati.W;
    entry.K = riccati.K;
    entry.alpha_u = 0.5;
  }

  /// The prediction the controller builds at `ref` from `entry` (W, α_u = 0.5).
  Prediction<2, double> MakePrediction() const {
    PredictionWeights<double> w;
    w.W = entry.W;
    w.alpha_u = 0.5;
    return almmpc::MakePrediction<2, double>(ErrorModelA(ref.Operating(), config.vehicle),
                                             ErrorModelB(ref.Operating(), config.vehicle), w);
  }
};

template <int P>
bool AllFinite(const StepResult<P, double>& r) {
  return internal::AllFinite(r.U) && internal::AllFinite(r.u) && internal::AllFinite(r.u_quantized) &&
         std::isfinite(r.mu) && std::isfinite(r.solver.lambda) && std::isfinite(r.solver.lambda_lower) &&
         std::isfinite(r.solver.f) && std::isfinite(r.solver.cost);
}

TEST_CASE("controller step equals the configured solver on Example 1", "[controller]") {
  ExampleOne example;
  test::StubSchedule schedule(example.entry);
  const StateVector<double> x(-0.1, -0.2, 0.2);
  for (SolverKind kind : kAllSolvers) {
    example.config.solver = kind;
    Controller<2, double> controller(example.config, schedule);
    REQUIRE(controller.config_valid());
    const StepResult<2, double> step = controller.Step(example.ref, x, true);
    INFO(SolverName(kind));
    CHECK(step.status == StepStatus::kOk);
    CHECK(step.fallback == FallbackInput::kNone);
    CHECK(AllFinite(step));
    const Prediction<2, double> p = example.MakePrediction();
    const SolverResult<2, double> direct = SolveMinMax(kind, p, x, MinMaxOptions<double>{});
    CHECK(step.u == direct.u);
    CHECK(step.solver.lambda_lower == Approx(p.lambda_low).epsilon(1e-15));
    CHECK(step.solver.f == Approx(p.f).epsilon(1e-15));
    CHECK(step.entry.W == example.entry.W);
    // (16) on what is transmitted.
    CHECK((step.u_quantized - step.u).norm() <= 1.0 * step.u.norm() / (std::sqrt(0.5) * 10.0) * (1 + 1e-12));
  }
}

TEST_CASE("the controller's input minimises the worst-case cost, computed independently", "[controller]") {
  // The worst case of (27) is evaluated by the tests' own trust-region solve (test_support.h),
  // not the library's. The exact-multiplier solvers (exact, newton) give a local minimum of it:
  // no small step in any of 400 random directions lowers it; structured minimises its own
  // structured worst case the same way; alm and nominal never beat exact's optimum.
  ExampleOne example;
  test::StubSchedule schedule(example.entry);
  std::mt19937 rng(17);
  std::normal_distribution<double> normal;
  for (const StateVector<double>& x :
       {StateVector<double>(-0.1, -0.2, 0.2), StateVector<double>(0.3, 0.1, -0.4), StateVector<double>(0, 0.05, 0)}) {
    double optimum = 0;
    for (SolverKind kind :
         {SolverKind::kExact, SolverKind::kNewton, SolverKind::kStructured, SolverKind::kAlm, SolverKind::kNominal}) {
      INFO(SolverName(kind) << " at x = " << x.transpose());
      example.config.solver = kind;
      Controller<2, double> controller(example.config, schedule);
      const StepResult<2, double> step = controller.Step(example.ref, x, true);
      REQUIRE(step.status == StepStatus::kOk);
      const Prediction<2, double> p = example.MakePrediction();
      const test::ReferenceProblem reference = test::MakeReferenceProblem(p, x);
      const test::Vec u(step.U);
      if (kind == SolverKind::kStructured || kind == SolverKind::kExact || kind == SolverKind::kNewton) {
        const auto cost = [&](const test::Vec& v) {
          return kind == SolverKind::kStructured ? test::StructuredWorstCase(reference)(v)
                                                 : test::WorstCaseCost(reference, v);
        };
        const double at = cost(u), step_size = 1e-4 * (1 + u.norm());
        if (kind == SolverKind::kExact) optimum = at;
        double lowest = at;
        for (int trial = 0; trial < 400; ++trial) {
          test::Vec d(u.size());
          for (int i = 0; i < d.size(); ++i) d(i) = normal(rng);
          lowest = std::min(lowest, cost(u + step_size * d.normalized()));
        }
        CHECK(lowest >= at * (1 - 1e-10));
        if (kind == SolverKind::kNewton) CHECK(at == Approx(optimum).epsilon(1e-9));
      } else {
        CHECK(test::WorstCaseCost(reference, u) >= optimum * (1 - 1e-9));
      }
    }
  }
}

TEST_CASE("alm stopped at H applies its last iterate and reports iteration-limit", "[controller]") {
  ExampleOne example;
  test::StubSchedule schedule(example.entry);
  const StateVector<double> x(-0.1, -0.2, 0.2);
  const Prediction<2, double> p = example.MakePrediction();
  // H = 1 never stops on η (L₀ = ∞); the default H = 100 does on this state.
  for (int h : {1, 100}) {
    INFO("H = " << h);
    example.config.alm.max_iterations = h;
    Controller<2, double> controller(example.config, schedule);
    const StepResult<2, double> step = controller.Step(example.ref, x, true);
    MinMaxOptions<double> options;
    options.alm.max_iterations = h;
    const SolverResult<2, double> direct = SolveMinMax(SolverKind::kAlm, p, x, options);
    const bool at_limit = direct.status == SolverStatus::kMaxIterations;
    CHECK(at_limit == (h == 1));
    CHECK(step.solver.status == direct.status);
    CHECK(step.status == (at_limit ? StepStatus::kIterationLimit : StepStatus::kOk));
    CHECK(AppliedSolverInput(step.status));
    // The input is the solver's, exactly as for a converged step.
    CHECK(step.fallback == FallbackInput::kNone);
    CHECK(step.u == direct.u);
    CHECK(step.U == direct.U);
    CHECK(step.solver.iterations == direct.iterations);
    CHECK(std::string(StepStatusName(step.status)) == (at_limit ? "iteration-limit" : "ok"));
  }
}

TEST_CASE("measurement dropout (γ = 0) gives the zero correction", "[controller]") {
  ExampleOne example;
  test::StubSchedule schedule(example.entry);
  for (SolverKind kind : kAllSolvers) {
    example.config.solver = kind;
    Controller<2, double> controller(example.config, schedule);
    const StepResult<2, double> step = controller.Step(example.ref, StateVector<double>(-0.1, -0.2, 0.2), false);
    CHECK(step.status == StepStatus::kMeasurementDropout);
    CHECK(step.fallback == FallbackInput::kZeroCorrection);
    CHECK(step.u.isZero(0));
    CHECK(step.u_quantized.isZero(0));
    CHECK(step.U.isZero(0));
    // A dropped step also ignores whatever the error buffer holds.
    const StepResult<2, double> nan_step =
        controller.Step(example.ref, StateVector<double>::Constant(std::nan("")), false);
    CHECK(nan_step.status == StepStatus::kMeasurementDropout);
    CHECK(AllFinite(nan_step));
  }
}

TEST_CASE("no NaN or Inf out for NaN, Inf and 1e300 errors", "[controller]") {
  const double inf = std::numeric_limits<double>::infinity();
  const StateVector<double> bad_inputs[] = {
      StateVector<double>(std::nan(""), 0, 0),   StateVector<double>(0, inf, 0),   StateVector<double>(-inf, inf, 1),
      StateVector<double>(1e300, -1e300, 1e300), StateVector<double>(1e300, 0, 0), StateVector<double>(0, 0, -1e300),
      StateVector<double>(1e-300, 0, 0),         StateVector<double>(0, 0, 0)};
  ExampleOne example;
  test::StubSchedule schedule(example.entry);
  for (SolverKind kind : kAllSolvers) {
    example.config.solver = kind;
    Controller<2, double> controller(example.config, schedule);
    for (const StateVector<double>& x : bad_inputs) {
      const StepResult<2, double> step = controller.Step(example.ref, x, true);
      INFO(SolverName(kind) << " x = " << x.transpose() << " status " << int(step.status));
      CHECK(AllFinite(step));
      if (!internal::AllFinite(x)) {
        CHECK(step.status == StepStatus::kNonFiniteError);
        CHECK(step.u.isZero(0));
      }
      if (std::abs(x(0)) == 1e300 || std::abs(x(2)) == 1e300) {
        // The robust cost ~1e600 overflows: the certified K x (finite) is applied instead.
        CHECK(step.status == StepStatus::kSolverFallback);
        CHECK(step.fallback == FallbackInput::kCertifiedGain);
        CHECK(step.u == InputVector<double>(example.entry.K * x));
      }
    }
  }
}

TEST_CASE("unavailable schedule, bad entries and invalid configuration are safe", "[controller]") {
  ExampleOne example;
  const StateVector<double> x(-0.1, -0.2, 0.2);
  test::StubSchedule unavailable(example.entry, ScheduleStatus::kUnavailable);
  Controller<2, double> controller(example.config, unavailable);
  StepResult<2, double> step = controller.Step(example.ref, x, true);
  CHECK(step.status == StepStatus::kScheduleUnavailable);
  CHECK(step.fallback == FallbackInput::kZeroCorrection);
  CHECK(step.u.isZero(0));
  CHECK(AllFinite(step));

  ScheduleEntry<double> nan_entry = example.entry;
  nan_entry.W(1, 1) = std::nan("");
  test::StubSchedule nan_schedule(nan_entry);
  Controller<2, double> nan_controller(example.config, nan_schedule);
  step = nan_controller.Step(example.ref, x, true);
  CHECK(step.status == StepStatus::kScheduleUnavailable);
  CHECK(AllFinite(step));

  // W indefinite: the prediction is invalid, the certified K x is used.
  ScheduleEntry<double> indefinite = example.entry;
  indefinite.W = -StateMatrix<double>::Identity();
  test::StubSchedule indefinite_schedule(indefinite);
  Controller<2, double> indefinite_controller(example.config, indefinite_schedule);
  step = indefinite_controller.Step(example.ref, x, true);
  CHECK(step.status == StepStatus::kSolverFallback);
  CHECK(step.fallback == FallbackInput::kCertifiedGain);
  CHECK(AllFinite(step));

  ControllerConfig<double> bad = example.config;
  bad.gamma_bar = 0;
  test::StubSchedule schedule(example.entry);
  Controller<2, double> bad_controller(bad, schedule);
  CHECK_FALSE(bad_controller.config_valid());
  step = bad_controller.Step(example.ref, x, true);
  CHECK(step.status == StepStatus::kInvalidConfig);
  CHECK(step.u.isZero(0));
  // γ̄ = 1 is outside the one rule too (the scenario's dropout.success_probability refuses it).
  bad.gamma_bar = 1;
  CHECK_FALSE(bad.IsValid());
  bad.gamma_bar = 0.999;
  CHECK(bad.IsValid());

  ReferenceSample<double> bad_ref = example.ref;
  bad_ref.heading_rad = std::nan("");
  step = Controller<2, double>(example.config, schedule).Step(bad_ref, x, true);
  CHECK(step.status == StepStatus::kInvalidReference);
  CHECK(AllFinite(step));
}

TEST_CASE("a certified-gain fallback near the largest double transmits a finite input (fuzzing regression)",
          "[controller]") {
  // The finding fuzz/regressions/fuzz_step/nonfinite-input.bin: an indefinite W (no prediction), a
  // gain K with K x = 1.797e308 and the alm solver. The step used to transmit u_quantized = inf.
  ExampleOne example;
  ScheduleEntry<double> entry = example.entry;
  entry.W = -StateMatrix<double>::Identity();
  entry.K.setZero();
  entry.K(0, 0) = std::numeric_limits<double>::max();
  entry.alpha_u = 0.4096;  // u/μ = 6.4 quantizes 10 % up: μ q(u/μ) overflows (quantizer_test.cpp)
  test::StubSchedule schedule(entry);
  Controller<2, double> controller(example.config, schedule);
  const StepResult<2, double> step = controller.Step(example.ref, StateVector<double>(1.0, -1.0, -1.0), true);
  CHECK(step.status == StepStatus::kSolverFallback);
  CHECK(step.fallback == FallbackInput::kCertifiedGain);
  CHECK(AllFinite(step));
  CHECK(step.u_quantized.isZero(0));
  CHECK(step.saturated);
}

TEST_CASE("closed loop on Example 1 with the synthetic quantization error stays finite and converges", "[controller]") {
  // x(k+1) = A_k x + γ(k) B_k (u + û), û = Δ_u cos(k) u/(√α_u M_u) (Section 4), γ Bernoulli(0.9).
  for (SolverKind kind : kAllSolvers) {
    ExampleOne example;
    example.config.solver = kind;
    std::mt19937 rng(77);
    std::bernoulli_distribution measured(example.config.gamma_bar);
    StateVector<double> x(-0.1, -0.2, 0.2);
    for (long k = 0; k < 300; ++k) {
      ExampleOne at(0.1 * double(k));
      test::StubSchedule schedule(at.entry);
      Controller<2, double> controller(example.config, schedule);
      const bool ok = measured(rng);
      const StepResult<2, double> step = controller.Step(at.ref, x, ok);
      REQUIRE(AllFinite(step));
      const InputVector<double> applied = step.u + SyntheticQuantizationError(k, step.u, 0.5, 1.0, 10.0);
      const OperatingPoint<double> op = at.ref.Operating();
      x = ErrorModelA(op, example.config.vehicle) * x +
          (ok ? 1.0 : 0.0) * ErrorModelB(op, example.config.vehicle) * applied;
    }
    INFO(SolverName(kind) << " final |x| " << x.norm());
    // The exact solver may keep U = 0 (the unstructured Y cancels any action, docs/design.md §6): only
    // finiteness is required of it; the others must track.
    CHECK(internal::AllFinite(x));
    if (kind != SolverKind::kExact) CHECK(x.norm() < 0.05);
  }
}

}  // namespace
}  // namespace almmpc
