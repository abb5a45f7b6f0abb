// almmpc tests — HorizonController::Step allocates nothing, on either path. malloc, calloc,
// realloc and free of the whole test executable are replaced by counting versions that forward
// to glibc (Eigen's dynamic storage and operator new both end in malloc). Not built under
// AddressSanitizer, which owns malloc itself.
#if !defined(__SANITIZE_ADDRESS__)
#include <atomic>
#include <cstddef>

#include <catch2/catch.hpp>

#include "Example1CircleTable.hpp"
#include "horizon/horizon_controller.h"
#include "online/generated_schedule.h"

extern "C" {
void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t count, std::size_t size);
void* __libc_realloc(void* p, std::size_t size);
void __libc_free(void* p);
}

namespace {
std::atomic<long> malloc_calls{0};
}

extern "C" {
void* malloc(std::size_t size) {
  malloc_calls.fetch_add(1, std::memory_order_relaxed);
  return __libc_malloc(size);
}
void* calloc(std::size_t count, std::size_t size) {
  malloc_calls.fetch_add(1, std::memory_order_relaxed);
  return __libc_calloc(count, size);
}
void* realloc(void* p, std::size_t size) {
  malloc_calls.fetch_add(1, std::memory_order_relaxed);
  return __libc_realloc(p, size);
}
void free(void* p) { __libc_free(p); }
}

namespace almmpc {
namespace {

TEST_CASE("HorizonController::Step does not allocate on the dense or the sparse path", "[horizon][allocation]") {
  // The counter works: a dynamic Eigen vector allocates through malloc.
  const long before_probe = malloc_calls.load();
  {
    Eigen::VectorXd probe(100);
    probe.setZero();
  }
  REQUIRE(malloc_calls.load() > before_probe);

  GeneratedSchedule<Example1CircleTable> schedule;
  const ControllerConfig<double> config;
  const Reference<double> circle;
  for (int p : {3, 8, 16, 64}) {
    HorizonController controller(config, schedule, p);
    double sink = 0;
    const long before = malloc_calls.load();
    for (int k = 0; k < 50; ++k) {
      const ReferenceSample<double> ref = circle.Sample(0.1 * k, config.vehicle.wheelbase_m);
      const StateVector<double> x(0.05 * (k % 7) - 0.15, 0.02 * (k % 5) - 0.04, 0.1 * (k % 3) - 0.1);
      const HorizonStepResult r = controller.Step(ref, x, k % 10 != 3);
      sink += r.u_quantized(0) + r.u_quantized(1);
    }
    const long calls = malloc_calls.load() - before;
    INFO("p = " << p << ", path " << HorizonPathName(controller.path()));
    CHECK(std::isfinite(sink));
    CHECK(calls == 0);
  }
}

}  // namespace
}  // namespace almmpc
#endif
