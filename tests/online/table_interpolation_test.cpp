// The table interpolation shared by the certifier, the table schedule and the generated code:
// exact at nodes, exact for affine data (linear), exact for quadratics (Catmull–Rom on a
// uniform grid, interior and — by the linear ghost nodes — affine data at the ends), periodic
// in φ, clamped with a flag on the other axes.
#include "online/table_interpolation.h"

#include <random>
#include <vector>

#include <catch2/catch.hpp>

namespace almmpc {
namespace {

// Fills every value k of grid point (i_phi, i_v, i_d) with f_k(φ_i, v_j, δ_k).
template <typename F>
std::vector<double> Fill(int n_phi, const TableAxis<double>& v, const TableAxis<double>& d, F f) {
  std::vector<double> values(static_cast<std::size_t>(n_phi * v.points * d.points * kTableValues));
  for (int a = 0; a < v.points; ++a)
    for (int b = 0; b < d.points; ++b)
      for (int c = 0; c < n_phi; ++c) {
        const double phi = 2 * M_PI * c / n_phi;
        const double speed = v.points == 1 ? v.min : v.min + (v.max - v.min) * a / (v.points - 1);
        const double steer = d.points == 1 ? d.min : d.min + (d.max - d.min) * b / (d.points - 1);
        for (int k = 0; k < kTableValues; ++k)
          values[static_cast<std::size_t>(TablePointIndex(c, a, b, n_phi, d.points) * kTableValues + k)] =
              f(k, phi, speed, steer);
      }
  return values;
}

constexpr double kRounding = 1e-12;  // sums of a few dozen O(1) products

}  // namespace

TEST_CASE("linear interpolation reproduces affine data in speed and steer exactly", "[interpolation]") {
  const TableAxis<double> v{0.05, 0.25, 5}, d{-1.0, 1.0, 7};
  auto f = [](int k, double, double speed, double steer) {
    return 1.0 + k + 3.0 * speed - 2.0 * steer + 0.5 * speed * k;
  };
  const auto values = Fill(12, v, d, f);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> us(0.05, 0.25), ud(-1, 1);
  for (int trial = 0; trial < 500; ++trial) {
    const double speed = us(rng), steer = ud(rng);
    // At a φ node the φ stencil is exact, so only the v, δ directions are tested here.
    const auto r =
        InterpolateTable(values.data(), nullptr, 12, v, d, 2 * M_PI * 3 / 12, speed, steer, Interpolation::kLinear);
    CHECK_FALSE(r.clamped);
    for (int k = 0; k < kTableValues; ++k) CHECK(r.values[k] == Approx(f(k, 0, speed, steer)).margin(kRounding));
  }
}

TEST_CASE("cubic (Catmull-Rom) reproduces quadratics in the interior and affine data everywhere", "[interpolation]") {
  const TableAxis<double> v{0.0, 1.0, 9}, d{0.0, 0.0, 1};
  auto quadratic = [](int k, double, double speed, double) { return 2.0 - k * speed + 3.0 * speed * speed; };
  auto affine = [](int k, double, double speed, double) { return 2.0 - k * speed; };
  const auto q = Fill(4, v, d, quadratic), a = Fill(4, v, d, affine);
  for (double speed = 0.0; speed <= 1.0; speed += 0.01) {
    const auto rq = InterpolateTable(q.data(), nullptr, 4, v, d, 0.0, speed, 0.0, Interpolation::kCubic);
    const auto ra = InterpolateTable(a.data(), nullptr, 4, v, d, 0.0, speed, 0.0, Interpolation::kCubic);
    const bool interior = speed >= 1.0 / 8 && speed <= 7.0 / 8;  // cells with both neighbours
    for (int k = 0; k < kTableValues; ++k) {
      if (interior) CHECK(rq.values[k] == Approx(quadratic(k, 0, speed, 0)).margin(kRounding));
      CHECK(ra.values[k] == Approx(affine(k, 0, speed, 0)).margin(kRounding));
    }
  }
  // Periodic φ: Catmull–Rom reproduces quadratics in the node index locally; test with a
  // function that is a quadratic of φ on the stencil of the cell [φ₄, φ₅] of 16 nodes.
  const int n = 16;
  const TableAxis<double> one{0.3, 0.3, 1};
  auto g = [&](int, double phi, double, double) {
    const double u = phi / (2 * M_PI) * n;
    return 1 + u - 0.25 * u * u;
  };
  const auto values = Fill(n, one, one, g);
  for (double u = 4.0; u <= 5.0; u += 0.125) {
    const auto r =
        InterpolateTable(values.data(), nullptr, n, one, one, 2 * M_PI * u / n, 0.3, 0.3, Interpolation::kCubic);
    CHECK(r.values[0] == Approx(1 + u - 0.25 * u * u).margin(kRounding));
  }
}

TEST_CASE("interpolation is exact at nodes, periodic in phi, and clamps with a flag", "[interpolation]") {
  const TableAxis<double> v{0.1, 0.2, 3}, d{-0.5, 0.5, 3};
  auto f = [](int k, double phi, double speed, double steer) { return std::sin(phi + k) + speed * steer; };
  const auto values = Fill(10, v, d, f);
  for (Interpolation scheme : {Interpolation::kLinear, Interpolation::kCubic}) {
    for (int c = 0; c < 10; ++c) {
      const double phi = 2 * M_PI * c / 10;
      const auto r = InterpolateTable(values.data(), nullptr, 10, v, d, phi, 0.15, 0.5, scheme);
      for (int k = 0; k < kTableValues; ++k) CHECK(r.values[k] == Approx(f(k, phi, 0.15, 0.5)).margin(kRounding));
      const auto wrapped = InterpolateTable(values.data(), nullptr, 10, v, d, phi + 6 * M_PI, 0.15, 0.5, scheme);
      const auto negative = InterpolateTable(values.data(), nullptr, 10, v, d, phi - 4 * M_PI, 0.15, 0.5, scheme);
      CHECK(wrapped.values[3] == Approx(r.values[3]).margin(1e-9));
      CHECK(negative.values[3] == Approx(r.values[3]).margin(1e-9));
    }
    const auto inside = InterpolateTable(values.data(), nullptr, 10, v, d, 1.0, 0.2, -0.5, scheme);
    const auto outside = InterpolateTable(values.data(), nullptr, 10, v, d, 1.0, 0.35, -0.9, scheme);
    CHECK_FALSE(inside.clamped);
    CHECK(outside.clamped);
    for (int k = 0; k < kTableValues; ++k)
      CHECK(outside.values[k] == inside.values[k]);  // the edge, not an extrapolation
    CHECK(InterpolateTable(values.data(), nullptr, 10, v, d, 1.0, std::nan(""), 0.0, scheme).clamped);
  }
  // An uncertified node with nonzero weight is reported.
  std::vector<std::uint8_t> feasible(90, 1);
  feasible[static_cast<std::size_t>(TablePointIndex(3, 1, 1, 10, 3))] = 0;
  CHECK(
      InterpolateTable(values.data(), feasible.data(), 10, v, d, 2 * M_PI * 3.5 / 10, 0.15, 0.0, Interpolation::kLinear)
          .uses_uncertified_point);
  CHECK_FALSE(
      InterpolateTable(values.data(), feasible.data(), 10, v, d, 2 * M_PI * 5.5 / 10, 0.15, 0.0, Interpolation::kLinear)
          .uses_uncertified_point);
}

}  // namespace almmpc
