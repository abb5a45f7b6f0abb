// almmpc tests — HorizonController::Step allocates nothing, on either path, with either solver. malloc, calloc,
// realloc and free of the whole test executable are replaced by counting versions that forward
// to glibc (Eigen's dynamic storage and operator new both end in malloc). Not built under
// AddressSanitizer, which owns malloc itself.
#if !defined(__SANITIZE_ADDRESS__)
#include <atomic>
#include <cstddef>
#include <cstdlib>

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

TEST_CASE("HorizonController::Step does not allocate on the dense or the sparse path, alm or newton",
          "[horizon][allocation]") {
  // The counter works: a dynamic Eigen vector allocates through malloc.
  const long before_probe = malloc_calls.load();
  {
    Eigen::VectorXd probe(100);
    probe.setZero();
  }
  REQUIRE(malloc_calls.load() > before_probe);

  GeneratedSchedule<Example1CircleTable> schedule;
  ControllerConfig<double> limited;  // limits tight enough to be active on most steps
  limited.limits.steer_max_rad = 0.3;
  limited.limits.steer_rate_max_radps = 0.5;
  limited.limits.speed_min_mps = 0.1;
  limited.limits.speed_max_mps = 0.4;
  limited.alm.safeguard = AlmSafeguard::kBracket;
  ControllerConfig<double> newton = limited;  // the exact multiplier (RunSecantLoop)
  newton.solver = SolverKind::kNewton;
  const Reference<double> circle;
  for (const ControllerConfig<double>& config : {ControllerConfig<double>{}, limited, newton}) {
    for (int p : {3, 8, 16, 64, -24}) {  // −24: the sparse KKT path at 24 (kAuto takes Riccati there)
      HorizonController controller(config, schedule, std::abs(p), p < 0 ? HorizonPath::kSparse : HorizonPath::kAuto);
      double sink = 0;
      int active = 0;
      const long before = malloc_calls.load();
      for (int k = 0; k < 50; ++k) {
        const ReferenceSample<double> ref = circle.Sample(0.1 * k, config.vehicle.wheelbase_m);
        const StateVector<double> x(0.05 * (k % 7) - 0.15, 0.02 * (k % 5) - 0.04, 0.1 * (k % 3) - 0.1);
        const HorizonStepResult r = controller.Step(ref, x, k % 10 != 3, ref.steer_rad + 0.01 * (k % 3));
        sink += r.u_quantized(0) + r.u_quantized(1);
        active += r.limits_active != 0;
      }
      const long calls = malloc_calls.load() - before;
      INFO("p = " << p << ", path " << HorizonPathName(controller.path()) << ", limits "
                  << (config.limits.Any() ? "on" : "off") << ", solver " << SolverName(config.solver));
      CHECK(std::isfinite(sink));
      CHECK(calls == 0);
      if (config.limits.Any()) CHECK(active > 10);  // the QP did run
    }
  }
}

}  // namespace
}  // namespace almmpc
#endif
