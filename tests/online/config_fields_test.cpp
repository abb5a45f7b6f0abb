// The field list of a controller configuration (online/config_fields.h): complete, distinct, and
// the scalar casts it drives round every number and keep everything else.
#include "online/config_fields.h"

#include <cstddef>
#include <set>
#include <string>
#include <type_traits>

#include <catch2/catch.hpp>

namespace almmpc {
namespace {

// A configuration whose every number, integer and flag differs from the defaults (field i gets a
// value of its own), so that a field the list skipped would keep its default and show.
ControllerConfig<double> Distinct() {
  ControllerConfig<double> c;
  int i = 0;
  ZipConfigFields(c, c, [&i](const char*, auto& field, auto&) {
    using T = std::remove_reference_t<decltype(field)>;
    ++i;
    if constexpr (std::is_floating_point_v<T>) field = 0.1 * i + 1.0 / 3.0;  // not a float number
    if constexpr (std::is_same_v<T, int>) field = 1000 + i;
    if constexpr (std::is_same_v<T, bool>) field = !field;
  });
  c.solver = SolverKind::kNewton;
  c.alm.safeguard = AlmSafeguard::kBracket;
  c.vehicle.discretization = Discretization::kZeroOrderHold;
  return c;
}

}  // namespace

TEST_CASE("the configuration's field list names every field once", "[config]") {
  ControllerConfig<double> c;
  std::set<std::string> names;
  int count = 0;
  std::size_t bytes = 0;
  ZipConfigFields(c, c, [&](const char* name, auto& field, auto&) {
    names.insert(name);
    ++count;
    bytes += sizeof(field);
  });
  CHECK(count == kConfigFieldCount);
  CHECK(names.size() == static_cast<std::size_t>(count));
  // Every byte of the configuration is a listed field or alignment padding: a field added to
  // ControllerConfig (or to a struct it holds) without a line in ZipConfigFields grows the size
  // past the listed bytes. The padding is today's: 3 enums (1 byte each), 4 bools, 6 ints among
  // 8-byte numbers, and the tail that rounds the size up to the 16-byte alignment of q2_diag
  // (Eigen's fixed-size 2-vector).
  const std::size_t padding = sizeof(ControllerConfig<double>) - bytes;
  INFO("sizeof " << sizeof(ControllerConfig<double>) << ", listed " << bytes);
  CHECK(padding == 53);
  CHECK(sizeof(ControllerConfig<double>) == 384);
}

TEST_CASE("CastConfig rounds every number to float and keeps the rest", "[config]") {
  const ControllerConfig<double> original = Distinct();
  const ControllerConfig<float> narrow = CastConfig<float>(original);
  const ControllerConfig<double> back = CastConfig<double>(narrow);
  int checked = 0;
  ZipConfigFields(back, original, [&](const char* name, const auto& b, const auto& o) {
    using T = std::remove_cv_t<std::remove_reference_t<decltype(o)>>;
    INFO(name);
    if constexpr (std::is_floating_point_v<T>) {
      CHECK(b == static_cast<double>(static_cast<float>(o)));
      CHECK(b != o);  // it went through float: 0.1 i + 1/3 is no float number
    } else {
      CHECK(b == o);
    }
    ++checked;
  });
  CHECK(checked == kConfigFieldCount);
  // The values really are the distinct ones, not the defaults.
  CHECK(back.solver == SolverKind::kNewton);
  CHECK(back.alm.max_iterations != ControllerConfig<double>{}.alm.max_iterations);
  CHECK(back.observer.enabled != ControllerConfig<double>{}.observer.enabled);
  // double → double is the identity.
  const ControllerConfig<double> same = CastConfig<double>(original);
  ZipConfigFields(same, original, [](const char* name, const auto& s, const auto& o) {
    INFO(name);
    CHECK(s == o);
  });
}

TEST_CASE("CastStepResult and CastSample widen a float step exactly", "[config]") {
  StepResult<2, float> step;
  step.u << 0.1f, -0.2f;
  step.u_quantized << 0.125f, -0.25f;
  step.mu = 3.5f;
  step.status = StepStatus::kIterationLimit;
  step.fallback = FallbackInput::kCertifiedGain;
  step.solver.lambda = 2034.85f;
  step.solver.iterations = 7;
  step.entry.W(1, 2) = 4.25f;
  step.entry.K(1, 0) = -0.75f;
  step.entry.alpha_u = 0.3f;
  step.limits_active = 5;
  step.projected = true;
  step.steer_feedforward_rad = 0.01f;
  step.observer_heading_rad = -0.02f;
  step.U << 1, 2, 3, 4;
  const StepResult<2, double> wide = CastStepResult<double>(step);
  CHECK(wide.u(1) == static_cast<double>(step.u(1)));
  CHECK(wide.u_quantized(0) == 0.125);
  CHECK(wide.mu == 3.5);
  CHECK(wide.status == StepStatus::kIterationLimit);
  CHECK(wide.fallback == FallbackInput::kCertifiedGain);
  CHECK(wide.solver.lambda == static_cast<double>(step.solver.lambda));
  CHECK(wide.solver.iterations == 7);
  CHECK(wide.entry.W(1, 2) == 4.25);
  CHECK(wide.entry.K(1, 0) == -0.75);
  CHECK(wide.limits_active == 5);
  CHECK(wide.projected);
  CHECK(wide.steer_feedforward_rad == static_cast<double>(0.01f));
  CHECK(wide.observer_heading_rad == static_cast<double>(-0.02f));
  CHECK(wide.U(3) == 4);
  // Every member distinct, so that a member cast into another's place shows.
  ReferenceSample<double> r{0.5, 1.5, 2.5, 1.0 / 3.0, 4.5, 0.0625, 0.125, 5.5, 0.7, 6.5};
  const ReferenceSample<float> n = CastSample<float>(r);
  CHECK(n.time_s == 0.5f);
  CHECK(n.x_m == 1.5f);
  CHECK(n.y_m == 2.5f);
  CHECK(n.heading_rad == static_cast<float>(1.0 / 3.0));
  CHECK(n.speed_mps == 4.5f);
  CHECK(n.curvature_per_m == 0.0625f);
  CHECK(n.steer_rad == 0.125f);
  CHECK(n.heading_rate_radps == 5.5f);
  CHECK(n.accel_mps2 == 0.7f);
  CHECK(n.heading_accel_radps2 == 6.5f);
}

}  // namespace almmpc
