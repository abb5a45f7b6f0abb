// The error model (4) and its exact zero-order-hold discretisation against the matrix exponential
// of the continuous linearisation, computed here by its Taylor series.
#include "online/model.h"

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <random>

#include <Eigen/Dense>

namespace almmpc {
namespace {

// e^{M} by the Taylor series (M small: ‖M‖ < 1 here, 40 terms reach rounding).
Eigen::Matrix<double, 5, 5> Exponential(const Eigen::Matrix<double, 5, 5>& m) {
  Eigen::Matrix<double, 5, 5> sum = Eigen::Matrix<double, 5, 5>::Identity(), term = sum;
  for (int k = 1; k < 40; ++k) {
    term = term * m / k;
    sum += term;
  }
  return sum;
}

TEST_CASE("zero-order hold: (A, B) is the exponential of the continuous linearisation", "[model]") {
  // Van Loan: exp([[A_c, B_c], [0, 0]] T) = [[A, B], [0, I]] for the held input.
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int trial = 0; trial < 200; ++trial) {
    VehicleParams<double> vehicle{0.2 + 3 * unit(rng), 0.01 + 0.1 * unit(rng), Discretization::kZeroOrderHold};
    const OperatingPoint<double> op{-4 + 8 * unit(rng), 0.1 + 20 * unit(rng), -0.6 + 1.2 * unit(rng)};
    const double v = op.speed_mps, phi = op.heading_rad, delta = op.steer_rad, l = vehicle.wheelbase_m;
    Eigen::Matrix<double, 5, 5> m = Eigen::Matrix<double, 5, 5>::Zero();
    m(0, 2) = -v * std::sin(phi);
    m(1, 2) = v * std::cos(phi);
    m(0, 3) = std::cos(phi);
    m(1, 3) = std::sin(phi);
    m(2, 3) = std::tan(delta) / l;
    m(2, 4) = v / (l * std::cos(delta) * std::cos(delta));
    const Eigen::Matrix<double, 5, 5> e = Exponential(m * vehicle.sample_time_s);
    const StateMatrix<double> a = ErrorModelA(op, vehicle);
    const InputMatrix<double> b = ErrorModelB(op, vehicle);
    CHECK((a - e.topLeftCorner<3, 3>()).norm() <= 1e-12 * e.norm());
    CHECK((b - e.topRightCorner<3, 2>()).norm() <= 1e-12 * e.norm());
    // Euler differs from it by (T²/2) A_c B_c exactly, never zero for v ≠ 0, δ ≠ 0.
    vehicle.discretization = Discretization::kEuler;
    const InputMatrix<double> euler = ErrorModelB(op, vehicle);
    const Eigen::Matrix<double, 3, 2> correction =
        0.5 * vehicle.sample_time_s * vehicle.sample_time_s * m.topLeftCorner<3, 3>() * m.topRightCorner<3, 2>();
    CHECK((b - euler - correction).norm() <= 1e-13 * e.norm());
    CHECK(ErrorModelA(op, vehicle) == a);
  }
}

TEST_CASE("zero-order hold keeps the heading symmetry B(φ) = P(φ) B(0)", "[model]") {
  const VehicleParams<double> vehicle{2.7, 0.05, Discretization::kZeroOrderHold};
  const InputMatrix<double> b0 = ErrorModelB(OperatingPoint<double>{0.0, 12.0, 0.1}, vehicle);
  for (double phi : {0.3, 1.7, -2.9, 6.0}) {
    StateMatrix<double> p = StateMatrix<double>::Identity();
    p.topLeftCorner<2, 2>() << std::cos(phi), -std::sin(phi), std::sin(phi), std::cos(phi);
    const InputMatrix<double> b = ErrorModelB(OperatingPoint<double>{phi, 12.0, 0.1}, vehicle);
    CHECK((b - p * b0).norm() <= 1e-15 * b.norm() * 16);
  }
}

TEST_CASE("JoinError caps the position error's length, keeps its direction and the heading error", "[model][join]") {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> position(-20, 20), heading(-3, 3), cap(0.1, 10);
  for (int trial = 0; trial < 2000; ++trial) {
    const StateVector<double> x(position(rng), position(rng), heading(rng));
    const double d = cap(rng);
    const StateVector<double> j = JoinError(x, d);
    const double length = std::hypot(x(0), x(1)), joined = std::hypot(j(0), j(1));
    CHECK(j(2) == x(2));
    CHECK(joined == Approx(std::min(length, d)).epsilon(1e-12));
    CHECK(j(0) * x(1) - j(1) * x(0) == Approx(0).margin(1e-9 * length * length));  // same direction
    CHECK(j(0) * x(0) + j(1) * x(1) >= 0);
    if (length <= d) CHECK(j == x);  // inside the cap: unchanged, bit for bit
  }
  // Off: a cap that is not > 0 (the scenario's 0, a NaN) leaves the error unchanged; so does a
  // non-finite error (the controller reports it as such).
  const StateVector<double> far(30, -40, 0.5);
  CHECK(JoinError(far, 0.0) == far);
  CHECK(JoinError(far, -1.0) == far);
  CHECK(JoinError(far, std::nan("")) == far);
  const StateVector<double> bad(std::nan(""), 1, 0);
  CHECK(std::isnan(JoinError(bad, 1.0)(0)));
  const StateVector<float> f = JoinError(StateVector<float>(3, 4, 0.25f), 1.0f);
  CHECK(f(0) == Approx(0.6f));
  CHECK(f(1) == Approx(0.8f));
}

}  // namespace
}  // namespace almmpc
