// almmpc tests — the prediction along the path (preview): the stage-varying Φ and F against a
// simulated trajectory, the held prediction as its special case, the per-stage limit rows against
// the absolute inputs they bound, and Controller::Step with a preview.
#include <catch2/catch.hpp>

#include <array>
#include <cmath>
#include <limits>
#include <random>

#include "online/controller.h"
#include "online/input_limits.h"
#include "online/prediction.h"
#include "tests/online/test_support.h"

namespace almmpc {
namespace {

constexpr int kPreviewP = 4;
constexpr double kPreviewRoundoff = 1e-12;

// Stage operating points drawn about the instance's: a curving, accelerating reference ahead.
StageModels<kPreviewP, double> DrawStages(std::mt19937& rng, const test::RandomInstance& instance,
                                          std::array<OperatingPoint<double>, kPreviewP>* ops) {
  std::uniform_real_distribution<double> unit(-1, 1);
  StageModels<kPreviewP, double> stages;
  for (int i = 0; i < kPreviewP; ++i) {
    OperatingPoint<double> op = instance.op;
    op.heading_rad += 0.3 * i * unit(rng);
    op.speed_mps = std::max(0.05, op.speed_mps * (1 + 0.3 * unit(rng)));
    op.steer_rad += 0.2 * unit(rng);
    (*ops)[i] = op;
    stages.A[i] = ErrorModelA(op, instance.vehicle);
    stages.B[i] = ErrorModelB(op, instance.vehicle);
  }
  return stages;
}

TEST_CASE("the prediction along the path reproduces the stage-varying model's trajectory", "[prediction][preview]") {
  std::mt19937 rng(41);
  std::normal_distribution<double> normal(0, 1);
  for (int trial = 0; trial < 25; ++trial) {
    const test::RandomInstance instance = test::MakeRandomInstance(rng);
    std::array<OperatingPoint<double>, kPreviewP> ops{};
    const StageModels<kPreviewP, double> stages = DrawStages(rng, instance, &ops);
    const Prediction<kPreviewP, double> p = MakePrediction<kPreviewP, double>(stages, instance.weights);
    REQUIRE(p.valid);
    StackedInput<kPreviewP, double> u;
    for (int i = 0; i < u.size(); ++i) u(i) = normal(rng);
    StackedState<kPreviewP, double> simulated;
    StateVector<double> x = instance.x;
    for (int k = 0; k <= kPreviewP; ++k) {
      simulated.segment<3>(3 * k) = x;
      if (k < kPreviewP) x = stages.A[k] * x + stages.B[k] * u.segment<2>(2 * k);
    }
    CHECK((p.Phi * instance.x + p.F * u - simulated).norm() <= kPreviewRoundoff * (1 + simulated.norm()));
    CHECK(p.F.topRows<3>().isZero(0));
    // F is block lower triangular: u_j acts on the states after it only.
    for (int i = 0; i <= kPreviewP; ++i)
      for (int j = i; j < kPreviewP; ++j) CHECK(p.F.block<3, 2>(3 * i, 2 * j).isZero(0));
    const Eigen::JacobiSVD<test::Mat> svd(test::Mat(p.F));
    CHECK(p.norm_F == Approx(svd.singularValues()(0)).epsilon(1e-10));
    CHECK(p.f == Approx(p.g * p.norm_F).epsilon(1e-14));
  }
}

TEST_CASE("the prediction along the path with every stage equal is the held prediction (18)", "[prediction][preview]") {
  std::mt19937 rng(42);
  for (int trial = 0; trial < 25; ++trial) {
    const test::RandomInstance instance = test::MakeRandomInstance(rng);
    StageModels<kPreviewP, double> stages;
    stages.A.fill(ErrorModelA(instance.op, instance.vehicle));
    stages.B.fill(ErrorModelB(instance.op, instance.vehicle));
    const Prediction<kPreviewP, double> along = MakePrediction<kPreviewP, double>(stages, instance.weights);
    const Prediction<kPreviewP, double> held = test::MakeInstancePrediction<kPreviewP>(instance);
    REQUIRE(along.valid);
    REQUIRE(held.valid);
    CHECK((along.Phi - held.Phi).norm() <= kPreviewRoundoff * (1 + held.Phi.norm()));
    CHECK((along.F - held.F).norm() <= kPreviewRoundoff * (1 + held.F.norm()));
    CHECK(along.Qw == held.Qw);
    CHECK(along.Q == held.Q);
    CHECK(along.lambda_low == held.lambda_low);
    CHECK(along.f == Approx(held.f).epsilon(1e-10));
  }
}

TEST_CASE("first_input_only bounds the first input's quantisation: f = g‖F_0‖₂, at most the sequence's f",
          "[prediction][preview]") {
  std::mt19937 rng(45);
  for (int trial = 0; trial < 25; ++trial) {
    test::RandomInstance instance = test::MakeRandomInstance(rng);
    std::array<OperatingPoint<double>, kPreviewP> ops{};
    const StageModels<kPreviewP, double> stages = DrawStages(rng, instance, &ops);
    const Prediction<kPreviewP, double> sequence = MakePrediction<kPreviewP, double>(stages, instance.weights);
    instance.weights.first_input_only = true;
    const Prediction<kPreviewP, double> first = MakePrediction<kPreviewP, double>(stages, instance.weights);
    REQUIRE(first.valid);
    const Eigen::JacobiSVD<test::Mat> svd(test::Mat(first.F.leftCols<2>()));
    CHECK(first.f == Approx(first.g * svd.singularValues()(0)).epsilon(1e-10));
    CHECK(first.f <= sequence.f * (1 + 1e-12));
    CHECK(first.norm_F == sequence.norm_F);  // ‖F‖₂ itself is unchanged (the solvers' scales use it)
    // The bound holds: ‖F_0 û‖ ≤ f ‖U‖ for every û with ‖û‖ ≤ g‖u_0‖.
    std::normal_distribution<double> normal(0, 1);
    for (int k = 0; k < 20; ++k) {
      StackedInput<kPreviewP, double> u;
      for (int i = 0; i < u.size(); ++i) u(i) = normal(rng);
      Eigen::Vector2d q(normal(rng), normal(rng));
      q *= first.g * u.head<2>().norm() / q.norm();
      CHECK((first.F.leftCols<2>() * q).norm() <= first.f * u.norm() * (1 + 1e-12));
    }
  }
}

TEST_CASE("the prediction along the path is invalid when any stage is not finite", "[prediction][preview]") {
  std::mt19937 rng(43);
  const test::RandomInstance instance = test::MakeRandomInstance(rng);
  std::array<OperatingPoint<double>, kPreviewP> ops{};
  for (int stage = 0; stage < kPreviewP; ++stage) {
    StageModels<kPreviewP, double> stages = DrawStages(rng, instance, &ops);
    stages.B[stage](0, 0) = std::numeric_limits<double>::quiet_NaN();
    CHECK_FALSE(MakePrediction<kPreviewP, double>(stages, instance.weights).valid);
  }
}

// With a prediction step m, stage 0 lasts T and the later stages mT: a rate row bounds the change
// between two stages' inputs by r times the time between their midpoints, (1 + m)T/2 and then mT.
TEST_CASE("per-stage limit rows bound each stage's absolute input and its change, for any prediction step",
          "[input-limits][preview]") {
  std::mt19937_64 rng(44);
  std::uniform_real_distribution<double> unit(-1, 1);
  const double sample_time = 0.05;
  int loosened = 0;
  for (int trial = 0; trial < 400; ++trial) {
    const int m = 1 + trial % 5;
    const test::RandomLimits drawn = test::DrawLimits(rng);
    const InputLimits<double>& limits = drawn.limits;
    std::array<double, kPreviewP> speeds{}, steers{};
    for (int i = 0; i < kPreviewP; ++i) {
      speeds[i] = drawn.speed_mps + unit(rng);
      steers[i] = drawn.steer_rad + 0.05 * unit(rng);
    }
    const InputConstraints<kPreviewP, double> rows =
        MakeInputConstraints<kPreviewP, double>(limits, speeds, steers, sample_time, drawn.previous_steer_rad, m);
    // A random U meets every row exactly when its absolute inputs meet the limits stage by stage.
    StackedInput<kPreviewP, double> u;
    for (int i = 0; i < u.size(); ++i) u(i) = 0.1 * unit(rng) * (i % 2 == 0 ? 10 : 1);
    bool within = true, beyond_one_sample = false;
    const double slack = 1e-12;
    double rate_lo = 0, rate_hi = 0;
    const bool first_rate = FirstRateInterval(limits, sample_time, drawn.previous_steer_rad, &rate_lo, &rate_hi);
    for (int i = 0; i < kPreviewP; ++i) {
      const double v = speeds[i] + u(2 * i), d = steers[i] + u(2 * i + 1);
      if (v < limits.speed_min_mps - slack || v > limits.speed_max_mps + slack) within = false;
      if (limits.HasSteer() && std::abs(d) > limits.steer_max_rad + slack) within = false;
      if (!limits.HasSteerRate()) continue;
      if (i == 0) {
        if (first_rate && (d < rate_lo - slack || d > rate_hi + slack)) within = false;
      } else {
        const double between = i == 1 ? 0.5 * (1 + m) * sample_time : m * sample_time;
        const double change = std::abs(d - (steers[i - 1] + u(2 * i - 1)));
        if (change > limits.steer_rate_max_radps * between + slack) within = false;
        if (change > limits.steer_rate_max_radps * sample_time + slack) beyond_one_sample = true;
      }
    }
    const double violation = rows.MaxViolation(u);
    if (within) CHECK(violation <= 1e-11);
    if (!within) CHECK(violation > 0);
    if (within && beyond_one_sample) ++loosened;  // admitted only because the stages are longer
    if (m > 1) continue;
    // m = 1: the default's rows bit for bit, and with every stage equal exactly the rows of the
    // held operating point.
    const InputConstraints<kPreviewP, double> plain =
        MakeInputConstraints<kPreviewP, double>(limits, speeds, steers, sample_time, drawn.previous_steer_rad);
    REQUIRE(plain.count == rows.count);
    for (int r = 0; r < rows.count; ++r) CHECK(plain.rows[r].bound == rows.rows[r].bound);
    speeds.fill(drawn.speed_mps);
    steers.fill(drawn.steer_rad);
    const InputConstraints<kPreviewP, double> along =
        MakeInputConstraints<kPreviewP, double>(limits, speeds, steers, sample_time, drawn.previous_steer_rad);
    const InputConstraints<kPreviewP, double> held = MakeInputConstraints<kPreviewP, double>(
        limits, drawn.speed_mps, drawn.steer_rad, sample_time, drawn.previous_steer_rad);
    REQUIRE(along.count == held.count);
    for (int r = 0; r < held.count; ++r) {
      CHECK(along.rows[r].bound == held.rows[r].bound);
      CHECK(along.rows[r].index[0] == held.rows[r].index[0]);
      CHECK(along.rows[r].index[1] == held.rows[r].index[1]);
      CHECK(along.rows[r].coefficient[0] == held.rows[r].coefficient[0]);
      CHECK(along.rows[r].coefficient[1] == held.rows[r].coefficient[1]);
    }
  }
  CHECK(loosened > 0);
}

TEST_CASE("with a prediction step m the later stages are modelled over mT at the preview's samples",
          "[controller][preview]") {
  ControllerConfig<double> config;
  config.prediction_step = 3;
  config.limits.steer_rate_max_radps = 1.0;
  REQUIRE(config.IsValid());
  Reference<double> circle;
  const double t0 = 1.5, T = config.vehicle.sample_time_s, l = config.vehicle.wheelbase_m;
  const ReferenceSample<double> ref = circle.Sample(t0, l);
  std::array<ReferenceSample<double>, kPreviewP> ahead{};
  for (int i = 0; i < kPreviewP; ++i) {
    ahead[i] = circle.Sample(t0 + (1 + 3 * i) * T, l);
    ahead[i].steer_rad += 0.01 * i;
  }
  ScheduleEntry<double> entry;
  entry.W = StateMatrix<double>::Identity();
  entry.alpha_u = 0.5;
  test::StubSchedule schedule(entry);
  internal::StepFrame<double> frame;
  frame.op = ref.Operating();
  frame.A = ErrorModelA(frame.op, config.vehicle);
  frame.B = ErrorModelB(frame.op, config.vehicle);
  std::array<StateMatrix<double>, kPreviewP> a{};
  std::array<InputMatrix<double>, kPreviewP> b{};
  std::array<double, kPreviewP> speeds{}, steers{};
  REQUIRE(
      internal::FillPreviewStages(config, schedule, kPreviewP, ref, ahead.data(), 0.0, &frame, a, b, speeds, steers));
  VehicleParams<double> coarse = config.vehicle;
  coarse.sample_time_s = 3 * T;
  CHECK(a[0] == frame.A);
  CHECK(b[0] == frame.B);
  for (int i = 1; i < kPreviewP; ++i) {
    CHECK(a[i] == ErrorModelA(ahead[i - 1].Operating(), coarse));
    CHECK(b[i] == ErrorModelB(ahead[i - 1].Operating(), coarse));
    CHECK(steers[i] == ahead[i - 1].steer_rad);
    CHECK((b[i] - ErrorModelB(ahead[i - 1].Operating(), config.vehicle)).norm() > 0);
  }
  // A prediction step outside [1, kMaxPredictionStep] is an invalid configuration.
  for (int bad : {0, -1, kMaxPredictionStep + 1}) {
    config.prediction_step = bad;
    CHECK_FALSE(config.IsValid());
  }
}

// Example 1's circle with a Riccati W, as the controller tests build it.
struct PreviewCircle {
  ControllerConfig<double> config;
  Reference<double> circle;
  ScheduleEntry<double> entry;
  PreviewCircle() {
    const ReferenceSample<double> ref = circle.Sample(0, config.vehicle.wheelbase_m);
    const test::RiccatiSolution riccati =
        test::SolveRiccati(ErrorModelA(ref.Operating(), config.vehicle), ErrorModelB(ref.Operating(), config.vehicle),
                           config.q1_diag.asDiagonal(), config.q2_diag.asDiagonal());
    entry.W = riccati.W;
    entry.K = riccati.K;
    entry.alpha_u = 0.5;
  }
};

TEST_CASE("Controller::Step with a preview of the held operating point steps as without one", "[controller][preview]") {
  PreviewCircle example;
  const ReferenceSample<double> ref = example.circle.Sample(1.0, example.config.vehicle.wheelbase_m);
  std::array<ReferenceSample<double>, kPreviewP> same{};
  same.fill(ref);
  const StateVector<double> x(-0.1, 0.05, 0.1);
  for (SolverKind kind : {SolverKind::kAlm, SolverKind::kExact, SolverKind::kNewton}) {
    example.config.solver = kind;
    example.config.limits.steer_max_rad = 0.9;
    example.config.limits.steer_rate_max_radps = 2.0;
    test::StubSchedule schedule(example.entry);
    Controller<kPreviewP, double> held(example.config, schedule);
    Controller<kPreviewP, double> along(example.config, schedule);
    const auto a = held.Step(ref, x, true, ref.steer_rad);
    const auto b = along.Step(ref, x, true, ref.steer_rad, true, same.data());
    REQUIRE(a.status == StepStatus::kOk);
    REQUIRE(b.status == StepStatus::kOk);
    CHECK((a.U - b.U).norm() <= 1e-9 * (1 + a.U.norm()));
  }
}

TEST_CASE("Controller::Step with a preview predicts along the path and keeps the limits on every stage",
          "[controller][preview]") {
  PreviewCircle example;
  example.config.solver = SolverKind::kExact;
  example.config.limits.steer_max_rad = 0.6;
  example.config.limits.steer_rate_max_radps = 1.0;
  const double t0 = 2.0, T = example.config.vehicle.sample_time_s, l = example.config.vehicle.wheelbase_m;
  // The circle's reference with a steering that changes along the horizon (a curve ahead).
  ReferenceSample<double> ref = example.circle.Sample(t0, l);
  std::array<ReferenceSample<double>, kPreviewP> ahead{};
  for (int i = 0; i < kPreviewP; ++i) {
    ahead[i] = example.circle.Sample(t0 + (i + 1) * T, l);
    ahead[i].steer_rad += 0.02 * (i + 1);
  }
  test::StubSchedule schedule(example.entry);
  Controller<kPreviewP, double> controller(example.config, schedule);
  const StateVector<double> x(0.2, -0.3, 0.25);
  const auto step = controller.Step(ref, x, true, ref.steer_rad, true, ahead.data());
  REQUIRE(step.status == StepStatus::kOk);
  CHECK(schedule.lookups() == 2);  // the current entry and W at the horizon's end
  // Every stage's absolute steering within the limits, each change within r T.
  double previous = ref.steer_rad;
  for (int i = 0; i < kPreviewP; ++i) {
    const double steer = (i == 0 ? ref.steer_rad : ahead[i - 1].steer_rad) + step.U(2 * i + 1);
    CHECK(std::abs(steer) <= 0.6 + 1e-9);
    CHECK(std::abs(steer - previous) <= 1.0 * T + 1e-9);
    previous = steer;
  }
  // A non-finite sample ahead is refused, with the zero correction.
  ahead[2].heading_rad = std::numeric_limits<double>::quiet_NaN();
  const auto refused = controller.Step(ref, x, true, ref.steer_rad, true, ahead.data());
  CHECK(refused.status == StepStatus::kInvalidReference);
  CHECK(refused.u.isZero(0));
}

}  // namespace
}  // namespace almmpc
