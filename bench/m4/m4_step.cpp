// almmpc on a Cortex-M4F under QEMU (mps2-an386): one Controller<P, float>::Step with a generated
// float table (m4_table.cpp), timed by SysTick on the processor clock. P = ALMMPC_M4_HORIZON
// (default 2); ALMMPC_M4_PREVIEW = 1 passes the reference's next P samples (the prediction along
// the path). bench/m4-step runs the image with -icount shift=0 (the virtual clock advances 1 ns
// per instruction executed), so a SysTick interval is an instruction count: ticks x (instructions
// per tick, calibrated below on a loop of known length). The image prints one line per region:
// label, ticks, ALM iterations, step status; and the stack the steps used, measured by painting
// the free RAM first (line "stack BYTES").
#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>

#include "online/controller.h"

extern "C" void m4_puts(const char* text);
almmpc::Schedule<float>& M4Schedule();
int M4Example();
int M4ClosedLoopSteps();
int M4RandomSteps();

#ifndef ALMMPC_M4_HORIZON
#define ALMMPC_M4_HORIZON 2
#endif
#ifndef ALMMPC_M4_PREVIEW
#define ALMMPC_M4_PREVIEW 0
#endif

extern "C" char __bss_end__[];  // link.ld: the end of the static data
extern "C" char __stack_top[];  // and the top of RAM, where the stack starts

namespace {

using Scalar = float;
constexpr int kHorizon = ALMMPC_M4_HORIZON;
constexpr bool kPreview = ALMMPC_M4_PREVIEW != 0;
constexpr std::uint32_t kPaint = 0xA5A5A5A5u;

// Fills the free RAM below the current stack pointer (less a margin) with kPaint.
__attribute__((noinline)) void PaintStack() {
  char here;
  volatile std::uint32_t* low = reinterpret_cast<volatile std::uint32_t*>(
      (reinterpret_cast<std::uintptr_t>(__bss_end__) + 1023u) & ~std::uintptr_t(3));
  volatile std::uint32_t* high =
      reinterpret_cast<volatile std::uint32_t*>((reinterpret_cast<std::uintptr_t>(&here) - 256u) & ~std::uintptr_t(3));
  for (volatile std::uint32_t* p = low; p < high; ++p) *p = kPaint;
}
// The stack's high-water mark: bytes from the top of RAM to the lowest word that is no longer kPaint.
std::uint32_t StackUsed() {
  const std::uintptr_t low = (reinterpret_cast<std::uintptr_t>(__bss_end__) + 1023u) & ~std::uintptr_t(3);
  const volatile std::uint32_t* p = reinterpret_cast<const volatile std::uint32_t*>(low);
  while (*p == kPaint) ++p;
  return static_cast<std::uint32_t>(reinterpret_cast<std::uintptr_t>(__stack_top) -
                                    reinterpret_cast<std::uintptr_t>(p));
}

volatile std::uint32_t* const kSystCsr = reinterpret_cast<volatile std::uint32_t*>(0xE000E010u);
volatile std::uint32_t* const kSystRvr = reinterpret_cast<volatile std::uint32_t*>(0xE000E014u);
volatile std::uint32_t* const kSystCvr = reinterpret_cast<volatile std::uint32_t*>(0xE000E018u);

void StartSysTick() {
  *kSystRvr = 0xFFFFFFu;  // 24-bit down-counter, free running
  *kSystCvr = 0;
  *kSystCsr = 0x5u;  // ENABLE, CLKSOURCE = processor clock, no interrupt
}
inline std::uint32_t Now() { return *kSystCvr; }
inline std::uint32_t Ticks(std::uint32_t start, std::uint32_t end) { return (start - end) & 0xFFFFFFu; }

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

// region LABEL[/INDEX] ticks T repeats R iterations I status S
void Report(const char* label, int index, std::uint32_t ticks, int repeats, int iterations, int status) {
  m4_puts("region ");
  m4_puts(label);
  if (index >= 0) {
    m4_puts("/");
    PutInt(index);
  }
  m4_puts(" ticks ");
  PutInt(static_cast<long>(ticks));
  m4_puts(" repeats ");
  PutInt(repeats);
  m4_puts(" iterations ");
  PutInt(iterations);
  m4_puts(" status ");
  PutInt(status);
  m4_puts("\n");
}

// The defaults are the paper's Examples 1 and 2 (l = 0.2 m, T = 0.1 s, Q1, Q2, γ̄ = 0.9, Δ_u = 1,
// M_u = 10, the ALM solver), as in examples/embedded/controller_example.cpp.
const almmpc::ControllerConfig<Scalar> kConfig{};

std::uint32_t rng_state = 11;
Scalar Uniform(Scalar half_width) {  // xorshift32 in [-half_width, half_width]
  rng_state ^= rng_state << 13;
  rng_state ^= rng_state >> 17;
  rng_state ^= rng_state << 5;
  return half_width * (Scalar(2) * static_cast<Scalar>(rng_state >> 8) / Scalar(1 << 24) - Scalar(1));
}

// A loop of exactly 2 n + 1 instructions (movs, then subs/bne n times), for the calibration.
__attribute__((noinline)) void KnownLoop(std::uint32_t n) {
  __asm__ volatile(
      "   movs r3, %0\n"
      "1: subs r3, r3, #1\n"
      "   bne 1b\n"
      :
      : "r"(n)
      : "r3", "cc");
}

}  // namespace

int main() {
  almmpc::Schedule<Scalar>& schedule = M4Schedule();
  static almmpc::Controller<kHorizon, Scalar> controller(kConfig, schedule);
  static std::array<almmpc::ReferenceSample<Scalar>, kHorizon> preview{};
  almmpc::Reference<Scalar> reference;  // Example 1's circle
  almmpc::StateVector<Scalar> x(Scalar(-0.1), Scalar(-0.2), Scalar(0.2));
  if (M4Example() == 2) {  // Example 2's figure-eight and its initial error
    reference.kind = almmpc::ReferenceKind::kFigureEight;
    x = almmpc::StateVector<Scalar>(Scalar(0), Scalar(-0.25), Scalar(2.2));
  }
  StartSysTick();
  PaintStack();

  // Calibration: an empty interval, and a loop of known length.
  std::uint32_t t0 = Now();
  std::uint32_t t1 = Now();
  Report("empty", -1, Ticks(t0, t1), 1, 0, 0);
  constexpr std::uint32_t kLoop = 1000000;
  t0 = Now();
  KnownLoop(kLoop);
  t1 = Now();
  Report("loop_2000001", -1, Ticks(t0, t1), 1, 0, 0);

  // The schedule lookup alone (what Step calls first), 100 times per interval.
  for (int k = 0; k < 3; ++k) {
    const auto op = reference.Sample(Scalar(2.0) * Scalar(k), kConfig.vehicle.wheelbase_m).Operating();
    almmpc::ScheduleEntry<Scalar> entry;
    almmpc::ScheduleStatus status{};
    t0 = Now();
    for (int r = 0; r < 100; ++r) {
      status = schedule.Lookup(op, &entry);
      __asm__ volatile("" ::: "memory");
    }
    t1 = Now();
    sink = entry.alpha_u;
    Report("lookup", k, Ticks(t0, t1), 100, 0, static_cast<int>(status));
  }

  // One step: the closed loop on the linear error model from the scenario's initial error, then
  // random errors in ±0.2 on the reference at t = 0.1 k (as the host benchmark's step_p2).
  int failures = 0;
  const int closed_loop_steps = M4ClosedLoopSteps();
  for (int k = 0; k < closed_loop_steps + M4RandomSteps(); ++k) {
    const bool closed_loop = k < closed_loop_steps;
    const int j = closed_loop ? k : k - closed_loop_steps;
    const auto ref = reference.Sample(Scalar(0.1) * Scalar(j), kConfig.vehicle.wheelbase_m);
    almmpc::StateVector<Scalar> e = x;
    if (!closed_loop) e = almmpc::StateVector<Scalar>(Uniform(Scalar(0.2)), Uniform(Scalar(0.2)), Uniform(Scalar(0.2)));
    if constexpr (kPreview)
      for (int i = 0; i < kHorizon; ++i)
        preview[static_cast<std::size_t>(i)] =
            reference.Sample(Scalar(0.1) * Scalar(j + i + 1), kConfig.vehicle.wheelbase_m);
    t0 = Now();
    const auto step = controller.Step(ref, e, true, std::numeric_limits<Scalar>::quiet_NaN(), true,
                                      kPreview ? preview.data() : nullptr);
    t1 = Now();
    const int status = static_cast<int>(step.status);
    Report(closed_loop ? "closed_loop" : "random", j, Ticks(t0, t1), 1, step.solver.iterations, status);
    if (closed_loop) {
      failures += status == static_cast<int>(almmpc::StepStatus::kOk) ||
                          status == static_cast<int>(almmpc::StepStatus::kIterationLimit)
                      ? 0
                      : 1;
      const auto op = ref.Operating();
      x = almmpc::ErrorModelA(op, kConfig.vehicle) * x + almmpc::ErrorModelB(op, kConfig.vehicle) * step.u_quantized;
    }
    sink = step.u_quantized[0];
  }
  m4_puts("stack ");
  PutInt(static_cast<long>(StackUsed()));
  m4_puts("\n");
  m4_puts(failures == 0 ? "done\n" : "closed loop: a step fell back (status other than 0 or 6)\n");
  return failures == 0 ? 0 : 1;
}
