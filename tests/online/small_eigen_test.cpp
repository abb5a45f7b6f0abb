#include "online/small_eigen.h"

#include <catch2/catch.hpp>
#include <cmath>
#include <limits>
#include <random>

#include <Eigen/Dense>

#include "online/prediction.h"

namespace almmpc {
namespace {

// A random orthogonal N×N matrix (QR of a Gaussian matrix).
template <int N>
Eigen::Matrix<double, N, N> RandomOrthogonal(std::mt19937& rng) {
  std::normal_distribution<double> normal(0, 1);
  Eigen::Matrix<double, N, N> g;
  for (int i = 0; i < N * N; ++i) g(i) = normal(rng);
  return Eigen::HouseholderQR<Eigen::Matrix<double, N, N>>(g).householderQ();
}

// V diag(d) Vᵀ with eigenvalues spread over decades, and the hard cases: a double, a near-double
// and an N-fold largest eigenvalue, and a zero one.
template <int N>
Eigen::Matrix<double, N, N> RandomSymmetric(std::mt19937& rng, int trial, bool semidefinite) {
  std::normal_distribution<double> normal(0, 1);
  Eigen::Matrix<double, N, 1> d;
  for (int i = 0; i < N; ++i) d(i) = std::exp(3 * normal(rng)) * (semidefinite || normal(rng) > 0 ? 1 : -1);
  const double largest = d.maxCoeff();
  switch (trial % 5) {
    case 1:
      d(0) = largest;
      break;  // double
    case 2:
      d(0) = largest * (1 - 1e-9);
      break;  // near-double
    case 3:
      d.setConstant(std::abs(largest));
      break;  // N-fold
    case 4:
      d(N - 1) = 0;
      break;  // singular
    default:
      break;
  }
  const Eigen::Matrix<double, N, N> v = RandomOrthogonal<N>(rng);
  const Eigen::Matrix<double, N, N> m = v * d.asDiagonal() * v.transpose();
  return 0.5 * (m + m.transpose());
}

template <int N>
void CheckAgainstEigen(bool semidefinite) {
  std::mt19937 rng(17 + N);
  int worst_iterations = 0;
  for (int trial = 0; trial < 20000; ++trial) {
    const Eigen::Matrix<double, N, N> m = RandomSymmetric<N>(rng, trial, semidefinite);
    int iterations = 0;
    const double lambda = LargestEigenvalue<N, double>(m, &iterations);
    const double reference =
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, N, N>>(m, Eigen::EigenvaluesOnly).eigenvalues()(N - 1);
    const double scale = m.norm();
    INFO("trial " << trial << " lambda " << lambda << " reference " << reference);
    REQUIRE(std::abs(lambda - reference) <= 64 * std::numeric_limits<double>::epsilon() * scale);
    REQUIRE(iterations >= 1);  // never the fallback on these matrices
    worst_iterations = std::max(worst_iterations, iterations);
  }
  CHECK(worst_iterations <= kLaguerreMaxIterations);
}

TEST_CASE("LargestEigenvalue agrees with Eigen's solver to a few ulps of the norm", "[small_eigen]") {
  SECTION("2x2, semidefinite") { CheckAgainstEigen<2>(true); }
  SECTION("4x4, semidefinite (FᵀF at p = 2)") { CheckAgainstEigen<4>(true); }
  SECTION("4x4, indefinite") { CheckAgainstEigen<4>(false); }
  SECTION("6x6, semidefinite") { CheckAgainstEigen<6>(true); }
}

TEST_CASE("LargestEigenvalue: the zero matrix, a diagonal one and non-finite input", "[small_eigen]") {
  int iterations = -2;
  CHECK(LargestEigenvalue<4, double>(Eigen::Matrix4d::Zero(), &iterations) == 0);
  CHECK(iterations == 0);
  const Eigen::Matrix4d diagonal = Eigen::Vector4d(1, 5, 2, 5).asDiagonal();
  CHECK(LargestEigenvalue<4, double>(diagonal) == Approx(5).epsilon(1e-15));
  Eigen::Matrix4d bad = diagonal;
  bad(1, 2) = bad(2, 1) = std::numeric_limits<double>::quiet_NaN();
  CHECK(std::isnan(LargestEigenvalue<4, double>(bad)));
  bad(1, 2) = bad(2, 1) = std::numeric_limits<double>::infinity();
  CHECK(std::isnan(LargestEigenvalue<4, double>(bad)));
}

TEST_CASE("LargestEigenvalue in float agrees with Eigen's solver in float", "[small_eigen]") {
  std::mt19937 rng(5);
  for (int trial = 0; trial < 2000; ++trial) {
    const Eigen::Matrix4f m = RandomSymmetric<4>(rng, trial, true).cast<float>();
    const float lambda = LargestEigenvalue<4, float>(m);
    const float reference = Eigen::SelfAdjointEigenSolver<Eigen::Matrix4f>(m, Eigen::EigenvaluesOnly).eigenvalues()(3);
    REQUIRE(std::abs(lambda - reference) <= 64 * std::numeric_limits<float>::epsilon() * m.norm());
  }
}

TEST_CASE("The prediction's ||F|| is the largest singular value of F", "[small_eigen]") {
  // F of (18) at random operating points: ‖F‖₂ against Eigen's SVD.
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> heading(-3.1, 3.1), speed(0, 30), steer(-0.5, 0.5);
  VehicleParams<double> vehicle{2.7, 0.05};
  const PredictionWeights<double> weights{};
  for (int trial = 0; trial < 5000; ++trial) {
    OperatingPoint<double> op;
    op.heading_rad = heading(rng);
    op.speed_mps = trial % 10 == 0 ? 0 : speed(rng);
    op.steer_rad = trial % 7 == 0 ? 0 : steer(rng);
    const Prediction<2, double> p =
        MakePrediction<2, double>(ErrorModelA(op, vehicle), ErrorModelB(op, vehicle), weights);
    REQUIRE(p.valid);
    const double reference = Eigen::JacobiSVD<Eigen::Matrix<double, 9, 4>>(p.F).singularValues()(0);
    REQUIRE(p.norm_F == Approx(reference).epsilon(1e-13));
  }
}

TEST_CASE("DecomposeSymmetric3 reconstructs the matrix with an orthogonal basis", "[small_eigen]") {
  std::mt19937 rng(3);
  for (int trial = 0; trial < 5000; ++trial) {
    const bool diagonal = trial % 2 == 0;
    Eigen::Matrix3d s = RandomSymmetric<3>(rng, trial, true);
    if (diagonal) s = Eigen::Matrix3d(s.diagonal().asDiagonal());
    Eigen::Matrix3d v;
    Eigen::Vector3d d;
    DecomposeSymmetric3(s, &v, &d);
    const double scale = s.cwiseAbs().maxCoeff();
    REQUIRE((v * d.asDiagonal() * v.transpose() - s).cwiseAbs().maxCoeff() <= 64e-16 * scale);
    REQUIRE((v.transpose() * v - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() <= 64e-16);
    if (diagonal) {
      CHECK(v == Eigen::Matrix3d::Identity());  // exact, no iteration
      CHECK(d == s.diagonal());
    }
  }
}

}  // namespace
}  // namespace almmpc
