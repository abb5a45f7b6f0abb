// libFuzzer target: bytes → a controller configuration, a reference sample, a measured error and
// a measurement flag (NaN, ±Inf, denormal and huge values included), with the schedule of the
// generated Example 1 or Example 2 table or a stub schedule that returns entries made of the
// bytes, and (when bytes remain) a step with a preview and a prediction step.
// Controller<2, double>::Step must return finite numbers and statuses in range; a crash, an
// exception or a sanitizer report is a finding too.
#include <array>
#include <cmath>
#include <cstdint>

#include "Example1CircleTable.hpp"
#include "Example2FigureEightTable.hpp"
#include "fuzz_support.h"
#include "online/controller.h"
#include "online/generated_schedule.h"

namespace {

using almmpc::fuzz::ByteReader;
using almmpc::fuzz::Require;

// A schedule whose every entry and status comes from the fuzzer's bytes.
class StubSchedule final : public almmpc::Schedule<double> {
 public:
  explicit StubSchedule(ByteReader* bytes) : bytes_(bytes) {}
  almmpc::ScheduleStatus Lookup(const almmpc::OperatingPoint<double>&, almmpc::ScheduleEntry<double>* entry) override {
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) entry->W(i, j) = bytes_->Double(i == j ? 20.0 : 1.0);
    for (int i = 0; i < 2; ++i)
      for (int j = 0; j < 3; ++j) entry->K(i, j) = bytes_->Double(i == j ? -1.0 : 0.1);
    entry->alpha_u = bytes_->Double(0.5);
    entry->max_eig = bytes_->Double(-1e-4);
    return static_cast<almmpc::ScheduleStatus>(bytes_->Byte() % 3);
  }

 private:
  ByteReader* bytes_;
};

bool Finite(double v) { return std::isfinite(v); }

void CheckResult(const almmpc::StepResult<2, double>& r) {
  // Every enum against its names table (online/enum_names.h), so that a new enumerator is known here.
  Require(almmpc::NamesValue(r.status, almmpc::kStepStatusNames), "step status out of range");
  Require(almmpc::NamesValue(r.fallback, almmpc::kFallbackInputNames), "fallback out of range");
  Require(almmpc::NamesValue(r.schedule_status, almmpc::kScheduleStatusNames), "schedule status out of range");
  Require(almmpc::NamesValue(r.solver.status, almmpc::kSolverStatusNames), "solver status out of range");
  Require(r.U.allFinite() && r.u.allFinite() && r.u_quantized.allFinite(), "non-finite input");
  Require(Finite(r.mu) && Finite(r.solver.lambda) && Finite(r.solver.lambda_lower) && Finite(r.solver.f) &&
              Finite(r.solver.cost),
          "non-finite solver statistic");
  Require(r.status != almmpc::StepStatus::kOk || r.fallback == almmpc::FallbackInput::kNone, "ok step with a fallback");
  if (r.fallback == almmpc::FallbackInput::kZeroCorrection)
    Require(r.u.isZero(0), "zero-correction fallback with u != 0");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  ByteReader bytes(data, size);
  almmpc::ControllerConfig<double> config;  // Example 1's values unless the bytes say otherwise
  config.vehicle.wheelbase_m = bytes.Double(config.vehicle.wheelbase_m);
  config.vehicle.sample_time_s = bytes.Double(config.vehicle.sample_time_s);
  for (int i = 0; i < 3; ++i) config.q1_diag(i) = bytes.Double(config.q1_diag(i));
  for (int i = 0; i < 2; ++i) config.q2_diag(i) = bytes.Double(config.q2_diag(i));
  config.gamma_bar = bytes.Double(config.gamma_bar);
  config.quantizer_error_bound = bytes.Double(config.quantizer_error_bound);
  config.quantizer_range = bytes.Double(config.quantizer_range);
  // No byte is read for the newer settings (the newton solver, the safeguard, newton's bound): they
  // come from the bits of the bytes already read, so that every committed corpus input and past
  // finding decodes as it did when it was found.
  const std::uint8_t solver_byte = bytes.Byte();
  const int solver = solver_byte % 5;  // 0…3 as before; 4: newton or (odd quotient) not a solver
  config.solver = static_cast<almmpc::SolverKind>(solver < 4 ? solver : 4 + (solver_byte / 5) % 2);
  config.alm.safeguard = static_cast<almmpc::AlmSafeguard>((solver_byte / 10) % 3);  // 2 is not a safeguard
  // Input units (quantizer.input_units) on an odd (solver_byte / 30): D = diag(1, √(q_v/q_δ)) of the
  // fuzzed Q2, which can be anything, an invalid configuration included.
  if ((solver_byte / 30) % 2 == 1) config.input_units(1) = std::sqrt(config.q2_diag(0) / config.q2_diag(1));
  // The slip observer on an odd (solver_byte / 60), its lateral-acceleration model on an odd
  // (solver_byte / 120); the reference's curvature then follows its steering (below).
  const bool observing = (solver_byte / 60) % 2 == 1;
  config.observer.enabled = observing;
  config.observer.lateral_accel = (solver_byte / 120) % 2 == 1;
  // H below 1000: the loop is bounded by H by design, and a huge H would only measure the
  // fuzzer's patience.
  const std::uint8_t iterations_byte = bytes.Byte(25);
  config.alm.max_iterations = 1 + iterations_byte % 250 * 4;
  config.newton.max_evaluations = 1 + iterations_byte % 64;  // 1 is invalid
  config.alm.sigma0 = bytes.Double(config.alm.sigma0);
  config.alm.rho = bytes.Double(config.alm.rho);
  config.alm.eta = bytes.Double(config.alm.eta);
  config.exact.search.relative_tolerance = bytes.Double(config.exact.search.relative_tolerance);
  config.exact.search.upper_margin = bytes.Double(config.exact.search.upper_margin);

  almmpc::ReferenceSample<double> ref;
  ref.heading_rad = bytes.Double(0.3);
  ref.speed_mps = bytes.Double(0.4);
  ref.steer_rad = bytes.Double(0.24497866312686414);
  if (observing) ref.curvature_per_m = std::tan(ref.steer_rad) / config.vehicle.wheelbase_m;
  almmpc::StateVector<double> error;
  error << bytes.Double(-0.1), bytes.Double(-0.2), bytes.Double(0.2);
  const bool measurement_ok = bytes.Bool(true);

  almmpc::GeneratedSchedule<Example1CircleTable> example1;
  almmpc::GeneratedSchedule<Example2FigureEightTable> example2;
  StubSchedule stub(&bytes);
  const std::uint8_t which = bytes.Byte() % 3;
  almmpc::Schedule<double>& schedule = which == 0   ? static_cast<almmpc::Schedule<double>&>(example1)
                                       : which == 1 ? static_cast<almmpc::Schedule<double>&>(example2)
                                                    : static_cast<almmpc::Schedule<double>&>(stub);
  almmpc::Controller<2, double> controller(config, schedule);
  // A few consecutive steps: the stub hands out new entries each time.
  const int steps = 1 + bytes.Byte() % 3;
  for (int k = 0; k < steps; ++k) {
    CheckResult(controller.Step(ref, error, measurement_ok));
    error(0) = bytes.Double(error(0));
  }
  // When bytes remain: the prediction along the path, two preview samples and the previous
  // steering from the bytes, with a prediction step of 0 (invalid) to 7. Read after everything
  // above, so the inputs that end earlier decode as they did before.
  if (bytes.Bool(false)) {
    config.prediction_step = bytes.Byte(1) % 8;
    almmpc::Controller<2, double> along(config, schedule);
    std::array<almmpc::ReferenceSample<double>, 2> preview{ref, ref};
    for (almmpc::ReferenceSample<double>& sample : preview) {
      sample.heading_rad = bytes.Double(sample.heading_rad);
      sample.speed_mps = bytes.Double(sample.speed_mps);
      sample.steer_rad = bytes.Double(sample.steer_rad);
    }
    CheckResult(along.Step(ref, error, measurement_ok, bytes.Double(ref.steer_rad), true, preview.data()));
  }
  return 0;
}
