// Replaces the global allocation functions of the whole test executable with counting versions
// that forward to malloc/free, and checks that Controller::Step allocates nothing.
#include <atomic>
#include <cstdlib>
#include <new>

#include <catch2/catch.hpp>

#include "online/controller.h"
#include "tests/online/test_support.h"

namespace {
std::atomic<long> allocation_count{0};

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

TEST_CASE("Controller::Step does not allocate", "[controller][allocation]") {
  // The counter works: a vector allocates.
  const long before_probe = allocation_count.load();
  { std::vector<int> probe(10); (void)probe; }
  REQUIRE(allocation_count.load() > before_probe);

  ControllerConfig<double> config;
  Reference<double> circle;
  const ReferenceSample<double> ref = circle.Sample(0.0, config.vehicle.wheelbase_m);
  const OperatingPoint<double> op = ref.Operating();
  const test::RiccatiSolution riccati =
      test::SolveRiccati(ErrorModelA(op, config.vehicle), ErrorModelB(op, config.vehicle),
                         config.q1_diag.asDiagonal(), config.q2_diag.asDiagonal());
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
    const long before = allocation_count.load();
    for (int repeat = 0; repeat < 3; ++repeat) {
      for (const StateVector<double>& x : states) {
        sink += controller.Step(ref, x, true).u_quantized.sum();
        sink += controller.Step(ref, x, false).u.sum();
        sink += controller_unavailable.Step(ref, x, true).u.sum();
        sink += controller_p1.Step(ref, x, true).u.sum();
      }
    }
    const long after = allocation_count.load();
    INFO(SolverName(kind));
    CHECK(after == before);
    CHECK(std::isfinite(sink));
  }
}

}  // namespace
}  // namespace almmpc
