// almmpc — a recorded path as a table: its samples at equal arc-length steps (arc length, time,
// position, heading, curvature, speed), the reference at a time or at an arc length, and the
// closest-point projection that gives the lateral error.
//
// This file is the single source of the path's lookup: offline's PathReference samples and
// projects through it, and `almmpc codegen --path` copies it verbatim into the generated route
// header, so that the firmware's reference is the simulator's (hence the include guard, no heap
// and no includes beyond the standard library).
#ifndef ALMMPC_ONLINE_PATH_TABLE_H_
#define ALMMPC_ONLINE_PATH_TABLE_H_

#include <cmath>

namespace almmpc {

/// One row of a path's arc-length table.
template <typename Scalar>
struct PathPoint {
  Scalar s_m{0};  ///< arc length from the path's start.
  Scalar t_s{0};  ///< time the reference reaches it, ∫ ds / v.
  Scalar x_m{0};
  Scalar y_m{0};
  Scalar heading_rad{0};      ///< φ, unwrapped along the path.
  Scalar curvature_per_m{0};  ///< κ.
  Scalar speed_mps{0};        ///< v > 0.
};

/// The table: `count` ≥ 2 points at equal arc-length steps from s = 0 to the length. A closed
/// path's last point is its first again, with the heading grown by the lap's turn 2πk.
template <typename Scalar>
struct PathView {
  const PathPoint<Scalar>* points = nullptr;
  int count = 0;
  bool closed = false;
  Scalar lap_turn_rad{0};
};

/// The reference at one time or arc length: the sample of online/reference.h, without its
/// interval fields (ToReferenceSample, online/path_sample.h, makes it one).
template <typename Scalar>
struct PathState {
  Scalar time_s{0};
  Scalar s_m{0};
  Scalar x_m{0};
  Scalar y_m{0};
  Scalar heading_rad{0};  ///< unwrapped: grows by the lap's turn on each lap of a closed path.
  Scalar speed_mps{0};
  Scalar curvature_per_m{0};
  Scalar steer_rad{0};  ///< δ_d = atan(l κ).
  Scalar heading_rate_radps{0};
};

/// The closest point of the path to a position.
template <typename Scalar>
struct PathFoot {
  Scalar s_m{0};          ///< arc length of the closest point (in [0, L) for a closed path).
  Scalar lateral_m{0};    ///< signed distance from the path to the position, > 0 to the left.
  Scalar heading_rad{0};  ///< path heading there (unwrapped, as in the table).
  Scalar x_m{0};
  Scalar y_m{0};
  /// Open path only: the closest point is the end point and the position lies past it.
  bool beyond_end = false;
};

/// The arc-length window around the hint that a projection searches first (PathNearestPoint), m.
inline constexpr double kPathProjectWindowM = 5.0;

template <typename Scalar>
Scalar PathClamp(Scalar value, Scalar lo, Scalar hi) {
  return value < lo ? lo : (hi < value ? hi : value);
}

/// The path at fraction f ∈ [0, 1] of segment i (0 ≤ i < count − 1): cubic Hermite in position
/// with the two samples' unit tangents (O(Δs⁴) on the spline), linear in the rest.
template <typename Scalar>
PathPoint<Scalar> PathInterpolate(const PathView<Scalar>& path, int i, Scalar f) {
  using std::cos;
  using std::sin;
  const PathPoint<Scalar>& a = path.points[i];
  const PathPoint<Scalar>& b = path.points[i + 1];
  const Scalar ds = b.s_m - a.s_m;
  const Scalar f2 = f * f, f3 = f2 * f;
  const Scalar h00 = 2 * f3 - 3 * f2 + 1, h10 = f3 - 2 * f2 + f, h01 = -2 * f3 + 3 * f2, h11 = f3 - f2;
  PathPoint<Scalar> p;
  p.s_m = a.s_m + f * ds;
  p.t_s = a.t_s + f * (b.t_s - a.t_s);
  p.x_m = h00 * a.x_m + h10 * ds * cos(a.heading_rad) + h01 * b.x_m + h11 * ds * cos(b.heading_rad);
  p.y_m = h00 * a.y_m + h10 * ds * sin(a.heading_rad) + h01 * b.y_m + h11 * ds * sin(b.heading_rad);
  p.heading_rad = a.heading_rad + f * (b.heading_rad - a.heading_rad);
  p.curvature_per_m = a.curvature_per_m + f * (b.curvature_per_m - a.curvature_per_m);
  p.speed_mps = a.speed_mps + f * (b.speed_mps - a.speed_mps);
  return p;
}

/// The segment whose member `key` brackets `value` (the last one at or below it), by bisection;
/// the first or last segment outside the table.
template <typename Scalar>
int PathSegment(const PathView<Scalar>& path, Scalar value, Scalar PathPoint<Scalar>::*key) {
  int lo = 0, hi = path.count - 1;  // points[lo].key <= value < points[hi].key, when inside
  while (hi - lo > 1) {
    const int mid = lo + (hi - lo) / 2;
    if (value < path.points[mid].*key) {
      hi = mid;
    } else {
      lo = mid;
    }
  }
  return lo;
}

/// The state at `local` along `key` (time or arc length, within one lap), plus a lap's turn.
template <typename Scalar>
PathState<Scalar> PathStateAt(const PathView<Scalar>& path, Scalar local, Scalar turn, Scalar PathPoint<Scalar>::*key,
                              Scalar wheelbase_m) {
  using std::atan;
  const int i = PathSegment(path, local, key);
  const Scalar span = path.points[i + 1].*key - path.points[i].*key;
  const PathPoint<Scalar> p =
      PathInterpolate(path, i, PathClamp((local - path.points[i].*key) / span, Scalar(0), Scalar(1)));
  PathState<Scalar> out;
  out.time_s = p.t_s;
  out.s_m = p.s_m;
  out.x_m = p.x_m;
  out.y_m = p.y_m;
  out.heading_rad = p.heading_rad + turn;
  out.speed_mps = p.speed_mps;
  out.curvature_per_m = p.curvature_per_m;
  out.steer_rad = atan(wheelbase_m * p.curvature_per_m);
  out.heading_rate_radps = p.curvature_per_m * p.speed_mps;
  return out;
}

/// The reference at `value` of `key` (time or arc length): a closed path repeats lap after lap,
/// its heading growing by the lap's turn; an open path holds its end (and its start before it).
template <typename Scalar>
PathState<Scalar> PathAlong(const PathView<Scalar>& path, Scalar value, Scalar PathPoint<Scalar>::*key,
                            Scalar wheelbase_m) {
  using std::floor;
  const Scalar period = path.points[path.count - 1].*key;
  Scalar local = value, turn = 0;
  if (path.closed) {
    const Scalar lap = floor(value / period);
    local = value - lap * period;
    turn = lap * path.lap_turn_rad;
  }
  local = PathClamp(local, Scalar(0), period);
  return PathStateAt(path, local, turn, key, wheelbase_m);
}

/// The reference at time t (the time-indexed reference of the paper's controller); time_s is t.
template <typename Scalar>
PathState<Scalar> PathAtTime(const PathView<Scalar>& path, Scalar t_s, Scalar wheelbase_m) {
  PathState<Scalar> out = PathAlong(path, t_s, &PathPoint<Scalar>::t_s, wheelbase_m);
  out.time_s = t_s;
  return out;
}

/// The reference at arc length s (laps of a closed path counted as for time); time_s is the time
/// the reference passes there in its lap.
template <typename Scalar>
PathState<Scalar> PathAtArc(const PathView<Scalar>& path, Scalar s_m, Scalar wheelbase_m) {
  return PathAlong(path, s_m, &PathPoint<Scalar>::s_m, wheelbase_m);
}

/// The point a lap-wrapped index k names (clamped to the ends of an open path).
template <typename Scalar>
int PathWrap(const PathView<Scalar>& path, long k) {
  const long n = path.count - 1;
  if (path.closed) return static_cast<int>(((k % n) + n) % n);
  return static_cast<int>(k < 0 ? 0 : (k > n ? n : k));
}

/// The nearest point of the table to (x, y): within ±window_m of arc length around s_hint_m, or
/// over the whole path when the hint is not finite, the window covers it, or the window's best
/// point lies on its edge (a local minimum only).
template <typename Scalar>
int PathNearestPoint(const PathView<Scalar>& path, Scalar x_m, Scalar y_m, Scalar s_hint_m, Scalar window_m) {
  using std::ceil;
  using std::floor;
  using std::isfinite;
  const int last = path.count - 1;
  const Scalar length = path.points[last].s_m;
  const Scalar ds = length / last;
  auto distance2 = [&](int k) {
    const Scalar dx = path.points[k].x_m - x_m, dy = path.points[k].y_m - y_m;
    return dx * dx + dy * dy;
  };
  const long half = static_cast<long>(ceil(window_m / ds));
  const long n = last;
  int best = 0;
  bool global = !isfinite(s_hint_m) || 2 * half + 1 >= n;
  if (!global) {
    const Scalar hint = path.closed ? s_hint_m - length * floor(s_hint_m / length) : s_hint_m;
    const long center = std::lround(PathClamp(hint, Scalar(0), length) / ds);
    const long lo = path.closed ? center - half : (center - half < 0 ? 0 : center - half);
    const long hi = path.closed ? center + half : (center + half > n ? n : center + half);
    long best_k = lo;
    Scalar best_d = Scalar(INFINITY);
    for (long k = lo; k <= hi; ++k) {
      const Scalar dk = distance2(PathWrap(path, k));
      if (dk < best_d) best_d = dk, best_k = k;
    }
    best = PathWrap(path, best_k);
    global = (best_k == lo && !(best_k == 0 && !path.closed)) || (best_k == hi && !(best_k == n && !path.closed));
  }
  if (global) {
    Scalar best_d = Scalar(INFINITY);
    for (int k = 0; k < (path.closed ? last : last + 1); ++k) {
      const Scalar dk = distance2(k);
      if (dk < best_d) best_d = dk, best = k;
    }
  }
  return best;
}

/// The closest point of the path to (x, y): the nearest table point (PathNearestPoint), then on
/// the two segments around it the chord's foot and three Newton steps on (p − c(f)) · τ(f) = 0
/// along the Hermite curve. Never allocates.
template <typename Scalar>
PathFoot<Scalar> PathProject(const PathView<Scalar>& path, Scalar x_m, Scalar y_m, Scalar s_hint_m, Scalar window_m) {
  using std::cos;
  using std::sin;
  const int last = path.count - 1;
  const Scalar length = path.points[last].s_m;
  const Scalar ds = length / last;
  const int best = PathNearestPoint(path, x_m, y_m, s_hint_m, window_m);
  int candidates[2];
  int count = 0;
  if (path.closed) {
    candidates[count++] = PathWrap(path, static_cast<long>(best) - 1);
    candidates[count++] = best % last;
  } else {
    if (best > 0) candidates[count++] = best - 1;
    if (best < last) candidates[count++] = best;
  }
  PathFoot<Scalar> result;
  Scalar best_d = Scalar(INFINITY);
  for (int c_index = 0; c_index < count; ++c_index) {
    const int j = candidates[c_index];
    const PathPoint<Scalar>& a = path.points[j];
    const PathPoint<Scalar>& b = path.points[j + 1];
    const Scalar cx = b.x_m - a.x_m, cy = b.y_m - a.y_m;
    Scalar f = PathClamp(((x_m - a.x_m) * cx + (y_m - a.y_m) * cy) / (cx * cx + cy * cy), Scalar(0), Scalar(1));
    for (int iteration = 0; iteration < 3; ++iteration) {
      const PathPoint<Scalar> c = PathInterpolate(path, j, f);
      const Scalar along = (x_m - c.x_m) * cos(c.heading_rad) + (y_m - c.y_m) * sin(c.heading_rad);
      f = PathClamp(f + along / ds, Scalar(0), Scalar(1));
    }
    const PathPoint<Scalar> c = PathInterpolate(path, j, f);
    const Scalar dx = x_m - c.x_m, dy = y_m - c.y_m;
    const Scalar d2 = dx * dx + dy * dy;
    if (d2 < best_d) {
      best_d = d2;
      result.s_m = c.s_m;
      result.x_m = c.x_m;
      result.y_m = c.y_m;
      result.heading_rad = c.heading_rad;
      result.lateral_m = -dx * sin(c.heading_rad) + dy * cos(c.heading_rad);
      result.beyond_end = !path.closed && j + 1 == last && f == Scalar(1) &&
                          dx * cos(c.heading_rad) + dy * sin(c.heading_rad) > Scalar(0);
    }
  }
  if (path.closed && result.s_m >= length) {
    result.s_m -= length;
    result.heading_rad -= path.lap_turn_rad;
  }
  return result;
}

/// The reference's clock of a car indexed by where it is (scenario key `reference_index: arc`):
/// the time at which the reference passes the car's foot on the path (its closest point), laps of
/// a closed path counted, so that the controller steps on the reference at the car's place
/// rather than at the time of day. A car that falls behind, or starts off the path, no longer
/// chases a point that runs away. On a lost measurement the clock runs on by the sample time.
/// Never allocates.
template <typename Scalar>
class PathClock {
 public:
  /// A measured position: the clock becomes the time of its foot (projected near the last one).
  Scalar Measure(const PathView<Scalar>& path, Scalar x_m, Scalar y_m) {
    const int last = path.count - 1;
    const Scalar length = path.points[last].s_m;
    const PathFoot<Scalar> foot = PathProject(path, x_m, y_m, s_hint_, static_cast<Scalar>(kPathProjectWindowM));
    if (path.closed && started_) {
      // A foot that moves by more than half a lap has crossed the start line.
      if (foot.s_m - s_hint_ < -length / 2) ++lap_;
      if (foot.s_m - s_hint_ > length / 2) --lap_;
    }
    s_hint_ = foot.s_m;
    started_ = true;
    time_s_ = static_cast<Scalar>(lap_) * path.points[last].t_s + PathAtArc(path, foot.s_m, Scalar(0)).time_s;
    return time_s_;
  }

  /// A lost measurement: the clock runs on by `sample_time_s` (it stays at 0 before the first
  /// measurement, the reference's start).
  Scalar Coast(Scalar sample_time_s) {
    if (started_) time_s_ += sample_time_s;
    return time_s_;
  }

  Scalar time_s() const { return time_s_; }

 private:
  Scalar s_hint_{Scalar(NAN)};
  Scalar time_s_{0};
  long lap_{0};
  bool started_ = false;
};

}  // namespace almmpc

#endif  // ALMMPC_ONLINE_PATH_TABLE_H_
