// Replaces the global allocation functions of the whole test executable with counting versions
// and checks that Controller::Step allocates nothing. Counted: every operator new (they forward
// to malloc/aligned_alloc) and, unless built under AddressSanitizer (which owns malloc itself),
// malloc, calloc and realloc (forwarded to glibc's __libc_* entry points, as in
// tests/horizon/horizon_allocation_test.cpp) — Eigen's dynamic storage goes through malloc, not
// operator new. The forwarding versions behave as glibc's own, so the other online tests that share
// this executable are unaffected.
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <new>
#include <vector>

#include <Eigen/Core>
#include <catch2/catch.hpp>

#include "online/controller.h"
#include "tests/online/test_support.h"

#if defined(__SANITIZE_ADDRESS__)
#define ALMMPC_COUNT_MALLOC 0
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define ALMMPC_COUNT_MALLOC 0
#endif
#endif
#ifndef ALMMPC_COUNT_MALLOC
#define ALMMPC_COUNT_MALLOC 1
#endif

namespace {
std::atomic<long> allocation_count{0};  // operator new
std::atomic<long> malloc_count{0};      // malloc, calloc, realloc

void* CountedAllocate(std::size_t size) {
  allocation_count.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void* CountedAllocateAligned(std::size_t size, std::align_val_t alignment) {
  allocation_count.fetch_add(1, std::memory_order_relaxed);
  const std::size_t a = static_cast<std::size_t>(alignment);
  const std::size_t rounded = ((size == 0 ? 1 : size) + a - 1) / a * a;
  if (void* p = std::aligned_alloc(a, rounded)) return p;
  throw std::bad_alloc();
}
}  // namespace

#if ALMMPC_COUNT_MALLOC
extern "C" {
void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t count, std::size_t size);
void* __libc_realloc(void* p, std::size_t size);
void __libc_free(void* p);

void* malloc(std::size_t size) {
  malloc_count.fetch_add(1, std::memory_order_relaxed);
  return __libc_malloc(size);
}
void* calloc(std::size_t count, std::size_t size) {
  malloc_count.fetch_add(1, std::memory_order_relaxed);
  return __libc_calloc(count, size);
}
void* realloc(void* p, std::size_t size) {
  malloc_count.fetch_add(1, std::memory_order_relaxed);
  return __libc_realloc(p, size);
}
void free(void* p) { __libc_free(p); }
}
#endif

void* operator new(std::size_t size) { return CountedAllocate(size); }
void* operator new[](std::size_t size) { return CountedAllocate(size); }
void* operator new(std::size_t size, const std::nothrow_t&) noexcept {
  allocation_count.fetch_add(1, std::memory_order_relaxed);
  return std::malloc(size == 0 ? 1 : size);
}
void* operator new[](std::size_t size, const std::nothrow_t&) noexcept {
  allocation_count.fetch_add(1, std::memory_order_relaxed);
  return std::malloc(size == 0 ? 1 : size);
}
void* operator new(std::size_t size, std::align_val_t a) { return CountedAllocateAligned(size, a); }
void* operator new[](std::size_t size, std::align_val_t a) { return CountedAllocateAligned(size, a); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }

namespace almmpc {
namespace {

// The counters work: a std::vector allocates through operator new and, where malloc is counted,
// a dynamic Eigen vector through malloc.
void CheckCountersWork() {
  const long before_new = allocation_count.load();
  {
    std::vector<int> probe(10);
    (void)probe;
  }
  REQUIRE(allocation_count.load() > before_new);
#if ALMMPC_COUNT_MALLOC
  const long before_malloc = malloc_count.load();
  {
    Eigen::VectorXd probe(100);
    probe.setZero();
  }
  REQUIRE(malloc_count.load() > before_malloc);
#endif
}

TEST_CASE("Controller::Step does not allocate", "[controller][allocation]") {
  CheckCountersWork();

  ControllerConfig<double> config;
  Reference<double> circle;
  const ReferenceSample<double> ref = circle.Sample(0.0, config.vehicle.wheelbase_m);
  const OperatingPoint<double> op = ref.Operating();
  const test::RiccatiSolution riccati =
      test::SolveRiccati(ErrorModelA(op, config.vehicle), ErrorModelB(op, config.vehicle), config.q1_diag.asDiagonal(),
                         config.q2_diag.asDiagonal());
  ScheduleEntry<double> entry;
  entry.W = riccati.W;
  entry.K = riccati.K;
  entry.alpha_u = 0.5;
  test::StubSchedule schedule(entry);
  test::StubSchedule unavailable(entry, ScheduleStatus::kUnavailable);
  const StateVector<double> states[] = {StateVector<double>(-0.1, -0.2, 0.2), StateVector<double>(0, 0, 0),
                                        StateVector<double>(std::nan(""), 0, 0), StateVector<double>(1e300, 0, -1e300),
                                        StateVector<double>(0.3, -0.4, 1.0)};
  constexpr SolverKind kinds[] = {SolverKind::kAlm, SolverKind::kExact, SolverKind::kStructured, SolverKind::kNominal};
  for (SolverKind kind : kinds) {
    config.solver = kind;
    Controller<2, double> controller(config, schedule);
    Controller<2, double> controller_unavailable(config, unavailable);
    Controller<1, double> controller_p1(config, schedule);
    double sink = 0;
    const long before = allocation_count.load(), before_malloc = malloc_count.load();
    for (int repeat = 0; repeat < 3; ++repeat) {
      for (const StateVector<double>& x : states) {
        sink += controller.Step(ref, x, true).u_quantized.sum();
        sink += controller.Step(ref, x, false).u.sum();
        sink += controller_unavailable.Step(ref, x, true).u.sum();
        sink += controller_p1.Step(ref, x, true).u.sum();
      }
    }
    const long after = allocation_count.load(), after_malloc = malloc_count.load();
    INFO(SolverName(kind));
    CHECK(after == before);
    CHECK(after_malloc == before_malloc);
    CHECK(std::isfinite(sink));
  }
}

TEST_CASE("Controller::Step with active input limits does not allocate, every solver",
          "[controller][allocation][limits]") {
  CheckCountersWork();
  // Car scale (l = 2.7 m, T = 0.05 s, v_d = 10 m/s) with |δ_e| ≤ 0.1 rad, |δ̇_e| ≤ 0.5 rad/s,
  // 8 ≤ v_e ≤ 12 m/s. δ_d = 0.11 lies beyond the steering limit, so U = 0 is infeasible and every
  // solver's QP has an active row; the previous steering 0.09 adds the first rate row.
  ControllerConfig<double> config;
  config.vehicle = {2.7, 0.05};
  config.q1_diag = {1, 1, 1};
  config.q2_diag = {1, 10};
  config.limits.steer_max_rad = 0.1;
  config.limits.steer_rate_max_radps = 0.5;
  config.limits.speed_min_mps = 8;
  config.limits.speed_max_mps = 12;
  const double previous_steer = 0.09;
  ReferenceSample<double> ref;
  ref.heading_rad = 0.3;
  ref.speed_mps = 10;
  ref.steer_rad = 0.11;
  const OperatingPoint<double> op = ref.Operating();
  const test::RiccatiSolution riccati =
      test::SolveRiccati(ErrorModelA(op, config.vehicle), ErrorModelB(op, config.vehicle), config.q1_diag.asDiagonal(),
                         config.q2_diag.asDiagonal());
  ScheduleEntry<double> entry;
  entry.W = riccati.W;
  entry.K = riccati.K;
  entry.alpha_u = 0.5;
  test::StubSchedule schedule(entry);
  const StateVector<double> states[] = {StateVector<double>(1.0, -1.0, 0.3), StateVector<double>(-0.5, 0.8, -0.1),
                                        StateVector<double>(0.0, 0.0, 0.0), StateVector<double>(2.0, 2.0, 0.5)};
  constexpr SolverKind kinds[] = {SolverKind::kAlm, SolverKind::kExact, SolverKind::kStructured, SolverKind::kNominal};
  for (SolverKind kind : kinds) {
    config.solver = kind;
    Controller<2, double> controller(config, schedule);
    REQUIRE(controller.config_valid());
    INFO(SolverName(kind));
    // Outside the counted region: the limits are active on every state (checked, not assumed).
    for (const StateVector<double>& x : states) {
      const StepResult<2, double> step = controller.Step(ref, x, true, previous_steer);
      INFO("x = [" << x.transpose() << "], status " << int(step.status));
      CHECK(step.status == StepStatus::kOk);
      CHECK(step.limits_active != 0);
    }
    double sink = 0;
    int active = 0;
    const long before = allocation_count.load(), before_malloc = malloc_count.load();
    for (int repeat = 0; repeat < 3; ++repeat) {
      for (const StateVector<double>& x : states) {
        const StepResult<2, double> step = controller.Step(ref, x, true, previous_steer);
        sink += step.u_quantized.sum();
        active += step.limits_active != 0;
      }
    }
    const long after = allocation_count.load(), after_malloc = malloc_count.load();
    CHECK(active == 3 * 4);
    CHECK(after == before);
    CHECK(after_malloc == before_malloc);
    CHECK(std::isfinite(sink));
  }
}

}  // namespace
}  // namespace almmpc
