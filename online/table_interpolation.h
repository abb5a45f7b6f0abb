// almmpc — interpolation of a gridded LMI table in its decision variables (W̄, S̄, ν′, m).
//
// LMI (19) is affine in its decision variables at a fixed operating point, so the table
// interpolates those (not W): φ_d periodically on [0, 2π), v_d and δ_d on clamped axes.
// The certifier (offline/) and the generated code (codegen/) use exactly this scheme.
#pragma once

#include "online/constants.h"
#include <cmath>
#include <cstdint>

namespace almmpc {

/// Per grid point: W̄ upper triangle (00, 01, 02, 11, 12, 22), S̄ row-major (6), ν′, m.
inline constexpr int kTableValues = 14;

enum class Interpolation : std::uint8_t {
  kLinear = 0,  ///< piecewise (multi)linear: reproduces affine data exactly.
  kCubic = 1,   ///< Catmull–Rom: reproduces polynomials of degree ≤ 2 on uniform grids (interior;
                ///< on a non-periodic axis the end cells use linear extrapolated ghost points).
};

/// A closed axis sampled at `points` equally spaced values; points = 1 is a constant.
template <typename Scalar>
struct TableAxis {
  Scalar min{0};
  Scalar max{0};
  int points{1};
};

/// At most 4 nodes with weights along one axis.
template <typename Scalar>
struct AxisStencil {
  int count{0};
  int index[4]{0, 0, 0, 0};
  Scalar weight[4]{0, 0, 0, 0};
  bool clamped{false};
};

template <typename Scalar>
void CatmullRomWeights(Scalar f, Scalar w[4]) {
  const Scalar f2 = f * f, f3 = f2 * f;
  w[0] = (-f3 + Scalar(2) * f2 - f) / Scalar(2);
  w[1] = (Scalar(3) * f3 - Scalar(5) * f2 + Scalar(2)) / Scalar(2);
  w[2] = (Scalar(-3) * f3 + Scalar(4) * f2 + f) / Scalar(2);
  w[3] = (f3 - f2) / Scalar(2);
}

/// Stencil along the periodic heading axis: nodes φ_i = 2π i / n.
template <typename Scalar>
AxisStencil<Scalar> PeriodicStencil(Scalar phi_rad, int n, Interpolation scheme) {
  using std::floor;
  AxisStencil<Scalar> s;
  const Scalar two_pi = Scalar(2) * Scalar(kPi);
  Scalar u = phi_rad / two_pi;
  u = (u - floor(u)) * Scalar(n);  // in [0, n]
  int i0 = static_cast<int>(floor(u));
  Scalar f = u - Scalar(i0);
  if (i0 >= n) i0 = n - 1, f = Scalar(1);
  if (i0 < 0) i0 = 0, f = Scalar(0);
  if (scheme == Interpolation::kLinear) {
    s.count = 2;
    s.index[0] = i0;
    s.index[1] = (i0 + 1) % n;
    s.weight[0] = Scalar(1) - f;
    s.weight[1] = f;
  } else {
    s.count = 4;
    CatmullRomWeights(f, s.weight);
    for (int k = 0; k < 4; ++k) s.index[k] = ((i0 - 1 + k) % n + n) % n;
  }
  return s;
}

/// Stencil along a clamped axis. Outside [min, max] the value is clamped and `clamped` set.
template <typename Scalar>
AxisStencil<Scalar> ClampedStencil(Scalar value, const TableAxis<Scalar>& axis, Interpolation scheme) {
  using std::floor;
  AxisStencil<Scalar> s;
  if (axis.points <= 1) {
    // A constant axis (e.g. the circle's speed): any other value is outside the table.
    using std::abs;
    s.count = 1;
    s.index[0] = 0;
    s.weight[0] = Scalar(1);
    s.clamped = !(abs(value - axis.min) <= Scalar(1e-9) * (Scalar(1) + abs(axis.min)));
    return s;
  }
  const int n = axis.points;
  Scalar u = (value - axis.min) / (axis.max - axis.min) * Scalar(n - 1);
  if (!(u >= Scalar(0))) u = Scalar(0), s.clamped = true;  // also catches NaN
  if (u > Scalar(n - 1)) u = Scalar(n - 1), s.clamped = true;
  int i0 = static_cast<int>(floor(u));
  if (i0 > n - 2) i0 = n - 2;
  const Scalar f = u - Scalar(i0);
  if (scheme == Interpolation::kLinear || n == 2) {
    s.count = 2;
    s.index[0] = i0;
    s.index[1] = i0 + 1;
    s.weight[0] = Scalar(1) - f;
    s.weight[1] = f;
    return s;
  }
  Scalar w[4];
  CatmullRomWeights(f, w);
  // Ghost nodes beyond the ends are linear extrapolations: v₋₁ = 2v₀ − v₁, v_n = 2v_{n−1} − v_{n−2}.
  if (i0 == 0) {
    w[1] += Scalar(2) * w[0];
    w[2] -= w[0];
    w[0] = Scalar(0);
  }
  if (i0 + 2 > n - 1) {
    w[2] += Scalar(2) * w[3];
    w[1] -= w[3];
    w[3] = Scalar(0);
  }
  s.count = 0;
  for (int k = 0; k < 4; ++k) {
    const int index = i0 - 1 + k;
    if (index < 0 || index > n - 1) continue;
    s.index[s.count] = index;
    s.weight[s.count] = w[k];
    ++s.count;
  }
  return s;
}

/// Index of grid point (φ_i, v_j, δ_k): φ fastest, then δ, then v.
inline int TablePointIndex(int i_phi, int i_speed, int i_steer, int n_phi, int n_steer) {
  return (i_speed * n_steer + i_steer) * n_phi + i_phi;
}

/// Result of one interpolation.
template <typename Scalar>
struct InterpolatedValues {
  Scalar values[kTableValues]{};
  bool clamped{false};
  bool uses_uncertified_point{false};  ///< a node with nonzero weight is not feasible.
};

/// Interpolates the 14 decision values at (φ, v, δ). `values` is point-major
/// (kTableValues per point, in TablePointIndex order); `feasible` (may be null) flags points.
template <typename Scalar>
InterpolatedValues<Scalar> InterpolateTable(const Scalar* values, const std::uint8_t* feasible, int n_phi,
                                            const TableAxis<Scalar>& speed, const TableAxis<Scalar>& steer,
                                            Scalar phi_rad, Scalar speed_mps, Scalar steer_rad,
                                            Interpolation scheme) {
  InterpolatedValues<Scalar> out;
  const AxisStencil<Scalar> sp = PeriodicStencil(phi_rad, n_phi, scheme);
  const AxisStencil<Scalar> sv = ClampedStencil(speed_mps, speed, scheme);
  const AxisStencil<Scalar> sd = ClampedStencil(steer_rad, steer, scheme);
  out.clamped = sv.clamped || sd.clamped;
  for (int a = 0; a < sv.count; ++a) {
    for (int b = 0; b < sd.count; ++b) {
      for (int c = 0; c < sp.count; ++c) {
        const Scalar w = sv.weight[a] * sd.weight[b] * sp.weight[c];
        if (w == Scalar(0)) continue;
        const int point = TablePointIndex(sp.index[c], sv.index[a], sd.index[b], n_phi, steer.points);
        if (feasible && !feasible[point]) out.uses_uncertified_point = true;
        const Scalar* v = values + static_cast<long>(point) * kTableValues;
        for (int k = 0; k < kTableValues; ++k) out.values[k] += w * v[k];
      }
    }
  }
  return out;
}

}  // namespace almmpc
