// almmpc embedding example: a 50 Hz firmware loop on the headers `almmpc codegen` emits from a
// scenario alone (docs/embedding.md, "Firmware from the scenario"). Measure, step, transmit; the
// loop passes the steering it sent on to the next step (the rate limit needs it).
//
//   ALMMPC_FIRMWARE   the generated name (default CarLoopFw: CarLoopFw.hpp, CarLoopFwController.hpp,
//                     CarLoopFwPath.hpp from configs/car-loop.json)
//   ALMMPC_HOSTED     define for a desktop build: the loop drives a forward-Euler kinematic car for
//                     20 s and prints the lateral error (the firmware would read its localisation
//                     and write its actuators instead). The car has the actuator the firmware is
//                     told (kInputDelayS in whole samples, then the steering lag kSteerTimeConstantS).
#include "examples/embedded/firmware_loop.h"

#include <array>
#include <cmath>
#include <cstddef>

#ifndef ALMMPC_FIRMWARE
#define ALMMPC_FIRMWARE CarLoopFw
#endif
#define ALMMPC_CAT(a, b) a##b
#define ALMMPC_NAME(a, b) ALMMPC_CAT(a, b)
#define ALMMPC_STRING(a) #a
#define ALMMPC_HEADER(a) ALMMPC_STRING(a.hpp)
#include ALMMPC_HEADER(ALMMPC_FIRMWARE)
#include ALMMPC_HEADER(ALMMPC_NAME(ALMMPC_FIRMWARE, Controller))
#include ALMMPC_HEADER(ALMMPC_NAME(ALMMPC_FIRMWARE, Path))

namespace {

using Firmware = ALMMPC_NAME(ALMMPC_FIRMWARE, Controller);
using Route = ALMMPC_NAME(ALMMPC_FIRMWARE, Path);
using Scalar = Firmware::Scalar;

/// The car as the firmware sees it: a pose to measure and a command to send, which reaches the
/// wheels through the firmware's told delay and steering lag.
struct Car {
  static constexpr int kDelaySamples = static_cast<int>(Firmware::kInputDelayS / Firmware::kSampleTimeS + Scalar(0.5));
  static_assert(kDelaySamples <= almmpc::kMaxDelaySamples, "the told delay exceeds the predictor's buffer");
  Scalar x_m, y_m, heading_rad;
  Scalar steer_rad;                                              // at the wheels (after the lag)
  std::array<example::Command<Scalar>, kDelaySamples + 1> sent;  // the commands still in the delay
  long count = 0;
  bool Measure(Scalar* x, Scalar* y, Scalar* heading) const {
    *x = x_m, *y = y_m, *heading = heading_rad;
    return true;  // a localisation that reports a lost fix returns false
  }
  void Transmit(const example::Command<Scalar>& command, Scalar wheelbase_m, Scalar t) {
    using std::cos;
    using std::exp;
    using std::sin;
    using std::tan;
    constexpr std::size_t n = kDelaySamples + 1;
    sent[static_cast<std::size_t>(count) % n] = command;
    ++count;
    // The command of kDelaySamples samples ago is in the slot after this one's; while the delay
    // fills, that slot still holds the start's command it was filled with.
    const example::Command<Scalar>& c = sent[static_cast<std::size_t>(count) % n];
    const Scalar tau = Firmware::kSteerTimeConstantS;
    steer_rad = tau > Scalar(0) ? c.steer_rad + (steer_rad - c.steer_rad) * exp(-t / tau) : c.steer_rad;
    x_m += t * c.speed_mps * cos(heading_rad);
    y_m += t * c.speed_mps * sin(heading_rad);
    heading_rad += t * c.speed_mps * tan(steer_rad) / wheelbase_m;
  }
};

example::FirmwareLoop<Firmware, Route> loop;  // static storage: no heap, no stack pressure

// Runs `steps` samples from 0.3 m left of the route's start; returns the largest lateral error of
// the last half.
Scalar RunLoop(long steps) {
  const almmpc::PathState<Scalar> start = Route::AtTime(Scalar(0));
  using std::cos;
  using std::sin;
  Car car{start.x_m - Scalar(0.3) * sin(start.heading_rad),
          start.y_m + Scalar(0.3) * cos(start.heading_rad),
          start.heading_rad,
          start.steer_rad,
          {},
          0};
  car.sent.fill({start.speed_mps, start.steer_rad});
  Scalar worst = 0;
  for (long k = 0; k < steps; ++k) {  // one pass per 20 ms tick (T of the scenario)
    Scalar x, y, heading;
    const bool measured = car.Measure(&x, &y, &heading);
    const example::Command<Scalar> command = loop.Step(k, x, y, heading, measured);
    car.Transmit(command, Route::kWheelbaseM, Firmware::kSampleTimeS);
    using std::abs;
    const Scalar lateral = abs(loop.LateralError(car.x_m, car.y_m));
    if (2 * k >= steps && lateral > worst) worst = lateral;
  }
  return worst;
}

}  // namespace

extern "C" float almmpc_firmware_run(long steps) { return static_cast<float>(RunLoop(steps)); }

#ifdef ALMMPC_HOSTED
#include <cstdio>
int main() {
  const long steps = static_cast<long>(Scalar(20) / Firmware::kSampleTimeS);
  const double worst = static_cast<double>(RunLoop(steps));
  std::printf("firmware loop (%s, %s): largest lateral error over the last 10 s %.4f m\n", Firmware::kScenarioName,
              sizeof(Scalar) == 4 ? "float" : "double", worst);
  return worst < 0.1 ? 0 : 1;
}
#else
int main() { return almmpc_firmware_run(1000) < 0.1f ? 0 : 1; }
#endif
