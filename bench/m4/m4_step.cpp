// almmpc on a Cortex-M4F under QEMU (mps2-an386): one Controller<2, float>::Step with a generated
// float table, between two marker calls. bench/m4-step runs this image with QEMU's per-instruction
// execution trace and counts the instructions between the markers; the image prints, region by
// region, what it measured (label, ALM iterations, step status), in the same order.
//
//   ALMMPC_TABLE, ALMMPC_TABLE_HEADER  the generated float table (almmpc codegen --scalar float)
//   ALMMPC_M4_FIGURE_EIGHT             Example 2's reference (default: Example 1's circle)
#include <cstdint>

#include "online/controller.h"
#include "online/generated_schedule.h"
#include ALMMPC_TABLE_HEADER

extern "C" void m4_puts(const char* text);

// The markers: distinct bodies, so that no pass folds them into one function.
extern "C" __attribute__((noinline, used)) void m4_mark_begin() { __asm__ volatile("nop"); }
extern "C" __attribute__((noinline, used)) void m4_mark_end() { __asm__ volatile("nop\n nop"); }

namespace {

using Table = ALMMPC_TABLE;
using Scalar = Table::Scalar;
static_assert(sizeof(Scalar) == 4, "bench/m4 measures the float table");

volatile float sink;

void PutInt(long value) {
  char buffer[24];
  char* p = buffer + sizeof(buffer) - 1;
  *p = '\0';
  const bool negative = value < 0;
  unsigned long v = negative ? static_cast<unsigned long>(-value) : static_cast<unsigned long>(value);
  do {
    *--p = static_cast<char>('0' + v % 10);
    v /= 10;
  } while (v != 0);
  if (negative) *--p = '-';
  m4_puts(p);
}

void Report(const char* label, int index, int iterations, int status) {
  m4_puts("region ");
  m4_puts(label);
  if (index >= 0) {
    m4_puts("/");
    PutInt(index);
  }
  m4_puts(" iterations ");
  PutInt(iterations);
  m4_puts(" status ");
  PutInt(status);
  m4_puts("\n");
}

// The defaults are the paper's Examples 1 and 2 (l = 0.2 m, T = 0.1 s, Q1, Q2, γ̄ = 0.9, Δ_u = 1,
// M_u = 10, the ALM solver), as in examples/embedded/controller_example.cpp.
almmpc::ControllerConfig<Scalar> Config() { return almmpc::ControllerConfig<Scalar>{}; }

almmpc::Reference<Scalar> MakeReference() {
  almmpc::Reference<Scalar> r;
#ifdef ALMMPC_M4_FIGURE_EIGHT
  r.kind = almmpc::ReferenceKind::kFigureEight;
#endif
  return r;
}

std::uint32_t rng_state = 11;
Scalar Uniform(Scalar half_width) {  // xorshift32 in [-half_width, half_width]
  rng_state ^= rng_state << 13;
  rng_state ^= rng_state >> 17;
  rng_state ^= rng_state << 5;
  return half_width * (Scalar(2) * static_cast<Scalar>(rng_state >> 8) / Scalar(1 << 24) - Scalar(1));
}

almmpc::GeneratedSchedule<Table> schedule;
almmpc::Controller<2, Scalar> controller(Config(), schedule);

int Step(const char* label, int index, const almmpc::ReferenceSample<Scalar>& ref, const almmpc::StateVector<Scalar>& x,
         almmpc::InputVector<Scalar>* u_quantized) {
  m4_mark_begin();
  const auto step = controller.Step(ref, x, true);
  m4_mark_end();
  *u_quantized = step.u_quantized;
  Report(label, index, step.solver.iterations, static_cast<int>(step.status));
  return static_cast<int>(step.status);
}

}  // namespace

int main() {
  const almmpc::ControllerConfig<Scalar> config = Config();
  const almmpc::Reference<Scalar> reference = MakeReference();

  // Calibration: the markers alone (subtracted from every region by bench/m4-step).
  m4_mark_begin();
  m4_mark_end();
  Report("empty", -1, 0, 0);

  // The table lookup alone, at a few headings on the reference.
  for (int k = 0; k < 3; ++k) {
    const auto op = reference.Sample(Scalar(2.0) * Scalar(k), config.vehicle.wheelbase_m).Operating();
    m4_mark_begin();
    const auto entry = Table::Lookup(op.heading_rad, op.speed_mps, op.steer_rad);
    m4_mark_end();
    sink = entry.W[0];
    Report("lookup", k, 0, entry.valid ? 0 : 1);
  }

  // The closed loop on the linear error model from the scenario's initial error.
#ifdef ALMMPC_M4_FIGURE_EIGHT
  almmpc::StateVector<Scalar> x(Scalar(0), Scalar(-0.25), Scalar(2.2));
#else
  almmpc::StateVector<Scalar> x(Scalar(-0.1), Scalar(-0.2), Scalar(0.2));
#endif
  int failures = 0;
  for (int k = 0; k < ALMMPC_M4_CLOSED_LOOP_STEPS; ++k) {
    const auto ref = reference.Sample(Scalar(0.1) * Scalar(k), config.vehicle.wheelbase_m);
    almmpc::InputVector<Scalar> u;
    const int status = Step("closed_loop", k, ref, x, &u);
    failures += status == static_cast<int>(almmpc::StepStatus::kOk) ||
                        status == static_cast<int>(almmpc::StepStatus::kIterationLimit)
                    ? 0
                    : 1;
    const auto op = ref.Operating();
    x = almmpc::ErrorModelA(op, config.vehicle) * x + almmpc::ErrorModelB(op, config.vehicle) * u;
  }

  // Random errors in ±0.2 on the reference at t = 0.1 k (as the host benchmark's step_p2).
  for (int k = 0; k < ALMMPC_M4_RANDOM_STEPS; ++k) {
    const auto ref = reference.Sample(Scalar(0.1) * Scalar(k), config.vehicle.wheelbase_m);
    const Scalar e0 = Uniform(Scalar(0.2)), e1 = Uniform(Scalar(0.2)), e2 = Uniform(Scalar(0.2));
    almmpc::InputVector<Scalar> u;
    Step("random", k, ref, almmpc::StateVector<Scalar>(e0, e1, e2), &u);
    sink = u[0];
  }
  m4_puts(failures == 0 ? "done\n" : "closed loop: a step fell back (status other than 0 or 6)\n");
  return failures == 0 ? 0 : 1;
}
