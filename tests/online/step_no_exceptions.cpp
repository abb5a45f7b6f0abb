// Compiled with -fno-exceptions -fno-rtti (tests/CMakeLists.txt): the controller's step path,
// instantiated for every solver, P = 1 and 2, double and float, must build and run without them.
#include <cmath>
#include <cstdio>

#include "online/controller.h"

namespace {

template <typename Scalar>
class FixedSchedule : public almmpc::Schedule<Scalar> {
 public:
  almmpc::ScheduleStatus Lookup(const almmpc::OperatingPoint<Scalar>&, almmpc::ScheduleEntry<Scalar>* entry) override {
    entry->W = almmpc::StateMatrix<Scalar>::Identity() * Scalar(20);
    entry->alpha_u = Scalar(0.5);
    entry->K.setZero();
    return almmpc::ScheduleStatus::kOk;
  }
};

template <int P, typename Scalar>
int RunAll() {
  int failures = 0;
  FixedSchedule<Scalar> schedule;
  almmpc::Reference<Scalar> circle;
  const almmpc::SolverKind kinds[] = {almmpc::SolverKind::kAlm, almmpc::SolverKind::kExact,
                                      almmpc::SolverKind::kStructured, almmpc::SolverKind::kNominal};
  for (almmpc::SolverKind kind : kinds) {
    almmpc::ControllerConfig<Scalar> config;
    config.solver = kind;
    almmpc::Controller<P, Scalar> controller(config, schedule);
    const auto ref = circle.Sample(Scalar(0), config.vehicle.wheelbase_m);
    const almmpc::StateVector<Scalar> x(Scalar(-0.1), Scalar(-0.2), Scalar(0.2));
    const auto step = controller.Step(ref, x, true);
    if (step.status != almmpc::StepStatus::kOk || !std::isfinite(step.u(0)) || !std::isfinite(step.u(1))) {
      std::printf("solver %s P=%d: status %d\n", almmpc::SolverName(kind), P, int(step.status));
      ++failures;
    }
    const auto dropped = controller.Step(ref, x, false);
    if (dropped.status != almmpc::StepStatus::kMeasurementDropout) ++failures;
  }
  return failures;
}

}  // namespace

int main() {
  const int failures = RunAll<1, double>() + RunAll<2, double>() + RunAll<2, float>();
  std::printf("step path without exceptions/RTTI: %d failures\n", failures);
  return failures == 0 ? 0 : 1;
}
