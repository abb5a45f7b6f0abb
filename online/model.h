// almmpc — linearised tracking-error model of the kinematic vehicle, eqs. (3)–(4).
#pragma once

#include <cmath>
#include <cstdint>
#include "online/constants.h"

#include <Eigen/Core>

namespace almmpc {

/// State error x = e − d = [x_e − x_d, y_e − y_d, φ_e − φ_d] (m, m, rad): 3×1.
template <typename Scalar>
using StateVector = Eigen::Matrix<Scalar, 3, 1>;
/// Input error u = u_e − u_d = [v_e − v_d, δ_e − δ_d] (m/s, rad): 2×1.
template <typename Scalar>
using InputVector = Eigen::Matrix<Scalar, 2, 1>;
template <typename Scalar>
using StateMatrix = Eigen::Matrix<Scalar, 3, 3>;
template <typename Scalar>
using InputMatrix = Eigen::Matrix<Scalar, 3, 2>;
/// State-feedback gain u = K x: 2×3.
template <typename Scalar>
using GainMatrix = Eigen::Matrix<Scalar, 2, 3>;

/// The operating point the error model is linearised at: the reference's heading φ_d,
/// speed v_d and steering angle δ_d at one sample.
template <typename Scalar>
struct OperatingPoint {
  Scalar heading_rad{0};
  Scalar speed_mps{0};
  Scalar steer_rad{0};
};

/// How the continuous linearisation ẋ = A_c x + B_c u of (1) about the reference becomes (4).
enum class Discretization : std::uint8_t {
  kEuler = 0,          ///< the paper's (4): A = I + A_c T, B = B_c T.
  kZeroOrderHold = 1,  ///< exact under a held input: A = e^{A_c T} = I + A_c T, B = (T I + A_c T²/2) B_c.
};

/// Vehicle and discretisation constants of (4).
template <typename Scalar>
struct VehicleParams {
  Scalar wheelbase_m{0.2};
  Scalar sample_time_s{0.1};
  Discretization discretization{Discretization::kEuler};
};

/// A_k of (4): forward-Euler discretisation of the Jacobian of (1) in the state,
///   A_k = [[1, 0, −v_d T sin φ_d], [0, 1, v_d T cos φ_d], [0, 0, 1]].
template <typename Scalar>
StateMatrix<Scalar> ErrorModelA(const OperatingPoint<Scalar>& op, const VehicleParams<Scalar>& vehicle) {
  using std::cos;
  using std::sin;
  const Scalar vt = op.speed_mps * vehicle.sample_time_s;
  StateMatrix<Scalar> a = StateMatrix<Scalar>::Identity();
  a(0, 2) = -vt * sin(op.heading_rad);
  a(1, 2) = vt * cos(op.heading_rad);
  return a;
}

/// B_k of (4), with the paper's misprint of B_k(3,1) corrected (docs/design.md §2):
///   B_k = [[T cos φ_d, 0], [T sin φ_d, 0], [T tan δ_d / l, T v_d / (l cos² δ_d)]].
/// The paper prints tan δ_d for B_k(3,1); its Example 1 value 0.125 = T tan δ_d / l confirms
/// the T/l factor (∂(v tan δ / l)/∂v times T).
///
/// With Discretization::kZeroOrderHold: A_c = [[0,0,−v_d sin φ_d],[0,0,v_d cos φ_d],[0,0,0]] is
/// nilpotent (A_c² = 0), so e^{A_c T} = I + A_c T is the same A_k, and
///   B_k = ∫₀ᵀ e^{A_c s} ds B_c = T B_c + (T²/2) A_c B_c,
/// which adds (T²/2) v_d [−sin φ_d; cos φ_d; 0] [tan δ_d / l, v_d / (l cos² δ_d)] to the Euler B_k:
/// the position moves within the sample in which the heading responds to the input. The
/// term is equivariant under heading rotation, as the Euler B_k is.
template <typename Scalar>
InputMatrix<Scalar> ErrorModelB(const OperatingPoint<Scalar>& op, const VehicleParams<Scalar>& vehicle) {
  using std::cos;
  using std::sin;
  using std::tan;
  const Scalar t = vehicle.sample_time_s;
  const Scalar l = vehicle.wheelbase_m;
  const Scalar c = cos(op.steer_rad);
  InputMatrix<Scalar> b = InputMatrix<Scalar>::Zero();
  b(0, 0) = t * cos(op.heading_rad);
  b(1, 0) = t * sin(op.heading_rad);
  b(2, 0) = t * tan(op.steer_rad) / l;
  b(2, 1) = t * op.speed_mps / (l * c * c);
  if (vehicle.discretization == Discretization::kZeroOrderHold) {
    const Scalar half_vt = Scalar(0.5) * t * op.speed_mps;  // (T/2) v_d; times the heading row of B_k = T B_c(3,:)
    for (int j = 0; j < 2; ++j) {
      b(0, j) += -half_vt * sin(op.heading_rad) * b(2, j);
      b(1, j) += half_vt * cos(op.heading_rad) * b(2, j);
    }
  }
  return b;
}

/// Wraps an angle to (−π, π].
template <typename Scalar>
Scalar WrapAngle(Scalar angle_rad) {
  using std::floor;
  const Scalar two_pi = Scalar(2) * Scalar(kPi);
  Scalar wrapped = angle_rad - two_pi * floor((angle_rad + Scalar(kPi)) / two_pi);
  if (wrapped <= -Scalar(kPi)) wrapped += two_pi;
  return wrapped;
}

/// The representative of `angle_rad` modulo 2π that is closest to `hint_rad` (unwrapping).
template <typename Scalar>
Scalar UnwrapNear(Scalar angle_rad, Scalar hint_rad) {
  return hint_rad + WrapAngle(angle_rad - hint_rad);
}

/// The error the controller steps on far from its reference (ControllerConfig::join_distance_m, applied
/// by Controller<P>::Step and HorizonController::Step; scenario key `join_distance_m`,
/// docs/tracking.md "Joining from off the path"): a position error longer than `join_distance_m`
/// is scaled to that length, its direction and the heading error kept, so that the controller
/// approaches as it would from that distance, where its linearisation about the reference still
/// holds. Off (x unchanged) when join_distance_m is not > 0; a non-finite x passes unchanged.
template <typename Scalar>
StateVector<Scalar> JoinError(const StateVector<Scalar>& x, Scalar join_distance_m) {
  using std::sqrt;
  const Scalar length = sqrt(x(0) * x(0) + x(1) * x(1));
  if (!(join_distance_m > Scalar(0)) || !(length > join_distance_m)) return x;
  const Scalar scale = join_distance_m / length;
  return StateVector<Scalar>(scale * x(0), scale * x(1), x(2));
}

namespace internal {

/// True when every entry of the matrix or vector is finite.
template <typename Matrix>
bool AllFinite(const Matrix& m) {
  for (int j = 0; j < m.cols(); ++j)
    for (int i = 0; i < m.rows(); ++i)
      if (!std::isfinite(m(i, j))) return false;
  return true;
}

}  // namespace internal

}  // namespace almmpc
