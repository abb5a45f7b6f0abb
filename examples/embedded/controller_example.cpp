// almmpc embedding example: the online controller with a generated table, and nothing else.
// Uses only the generated header (almmpc codegen) and the online/ headers (Eigen, fixed size,
// no heap, no exceptions). Build for a Cortex-M4 with --scalar float tables (docs/embedding.md).
//
//   ALMMPC_TABLE        the generated struct (default Example1CircleTable)
//   ALMMPC_TABLE_HEADER its header (default "Example1CircleTable.hpp")
//   ALMMPC_HOSTED       define to get a main() that prints the result (desktop builds)
#include "online/controller.h"
#include "online/generated_schedule.h"

#ifndef ALMMPC_TABLE
#define ALMMPC_TABLE Example1CircleTable
#endif
#ifndef ALMMPC_TABLE_HEADER
#define ALMMPC_TABLE_HEADER "Example1CircleTable.hpp"
#endif
#include ALMMPC_TABLE_HEADER

namespace example {

using Table = ALMMPC_TABLE;
using Scalar = Table::Scalar;

/// Example 1's controller (p = 2, the paper's weights): the constants a vehicle team would put
/// in its firmware configuration.
inline almmpc::ControllerConfig<Scalar> Config() {
  almmpc::ControllerConfig<Scalar> c;
  c.vehicle.wheelbase_m = Scalar(0.2);
  c.vehicle.sample_time_s = Scalar(0.1);
  c.gamma_bar = Scalar(0.9);
  c.quantizer_error_bound = Scalar(1);
  c.quantizer_range = Scalar(10);
  c.solver = almmpc::SolverKind::kAlm;
  return c;
}

/// Runs `steps` samples of the closed loop on the linear error model from x(0) and returns the
/// final error norm² (the firmware would send step.u_quantized to the actuators instead).
inline Scalar RunClosedLoop(int steps, Scalar* first_u) {
  static almmpc::GeneratedSchedule<Table> schedule;  // static: no heap, no stack pressure
  static almmpc::Controller<2, Scalar> controller(Config(), schedule);
  almmpc::Reference<Scalar> reference;  // the circle of Example 1 (its defaults)
  almmpc::StateVector<Scalar> x(Scalar(-0.1), Scalar(-0.2), Scalar(0.2));
  for (int k = 0; k < steps; ++k) {
    const almmpc::ReferenceSample<Scalar> ref = reference.Sample(Scalar(0.1) * Scalar(k), Scalar(0.2));
    const auto step = controller.Step(ref, x, true);
    if (k == 0) first_u[0] = step.u[0], first_u[1] = step.u[1];
    const auto op = ref.Operating();
    x = almmpc::ErrorModelA(op, Config().vehicle) * x + almmpc::ErrorModelB(op, Config().vehicle) * step.u_quantized;
  }
  return x.squaredNorm();
}

}  // namespace example

extern "C" float almmpc_example_run(int steps) {
  example::Scalar u[2];
  return static_cast<float>(example::RunClosedLoop(steps, u));
}

#ifdef ALMMPC_HOSTED
#include <cstdio>
int main() {
  example::Scalar u[2];
  const double final_error2 = static_cast<double>(example::RunClosedLoop(150, u));
  std::printf("%s: u(0) = [%.9g, %.9g], |x(15 s)|^2 = %.3g\n", sizeof(example::Scalar) == 4 ? "float" : "double",
              static_cast<double>(u[0]), static_cast<double>(u[1]), final_error2);
  return final_error2 < 1e-4 ? 0 : 1;
}
#else
int main() { return almmpc_example_run(150) < 1e-4f ? 0 : 1; }
#endif
