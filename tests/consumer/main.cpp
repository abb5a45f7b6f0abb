// Consumer of an installed almmpc::online: one controller step with a constant schedule.
#include <cmath>
#include <cstdio>

#include "online/controller.h"

namespace {

class ConstantSchedule final : public almmpc::Schedule<double> {
 public:
  almmpc::ScheduleStatus Lookup(const almmpc::OperatingPoint<double>&, almmpc::ScheduleEntry<double>* entry) override {
    entry->W = 10 * almmpc::StateMatrix<double>::Identity();
    entry->alpha_u = 0.5;
    entry->max_eig = -1e-4;
    return almmpc::ScheduleStatus::kOk;
  }
};

}  // namespace

int main() {
  ConstantSchedule schedule;
  almmpc::Controller<2, double> controller(almmpc::ControllerConfig<double>{}, schedule);
  almmpc::Reference<double> reference;
  const auto step = controller.Step(reference.Sample(0.0, 0.2), almmpc::StateVector<double>(-0.1, -0.2, 0.2), true);
  std::printf("consumer: status %d, u = [%g, %g]\n", static_cast<int>(step.status), step.u[0], step.u[1]);
  return step.status == almmpc::StepStatus::kOk && std::isfinite(step.u[0]) ? 0 : 1;
}
