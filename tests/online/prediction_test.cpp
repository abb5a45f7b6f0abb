#include "online/prediction.h"

#include <catch2/catch.hpp>

#include "tests/online/test_support.h"

namespace almmpc {
namespace {

constexpr double kRoundoffTolerance = 1e-12;  // a few hundred ulps of O(1) products

TEST_CASE("Φ and F reproduce a simulated trajectory of (4) with γ = 1", "[prediction]") {
  std::mt19937 rng(1);
  for (int trial = 0; trial < 20; ++trial) {
    const test::RandomInstance instance = test::MakeRandomInstance(rng);
    const Prediction<3, double> p = test::MakeInstancePrediction<3>(instance);
    REQUIRE(p.valid);
    const StateMatrix<double> a = ErrorModelA(instance.op, instance.vehicle);
    const InputMatrix<double> b = ErrorModelB(instance.op, instance.vehicle);
    std::normal_distribution<double> normal(0, 1);
    StackedInput<3, double> u;
    for (int i = 0; i < 6; ++i) u(i) = normal(rng);
    StackedState<3, double> simulated;
    StateVector<double> x = instance.x;
    for (int k = 0; k <= 3; ++k) {
      simulated.segment<3>(3 * k) = x;
      if (k < 3) x = a * x + b * u.segment<2>(2 * k);
    }
    CHECK((p.Phi * instance.x + p.F * u - simulated).norm() <= kRoundoffTolerance * (1 + simulated.norm()));
    CHECK(p.F.topRows<3>().isZero(0));
  }
}

TEST_CASE("‖F‖₂, f, λ_low and ω(λ) follow their definitions", "[prediction]") {
  std::mt19937 rng(2);
  for (int trial = 0; trial < 20; ++trial) {
    const test::RandomInstance instance = test::MakeRandomInstance(rng);
    const Prediction<2, double> p = test::MakeInstancePrediction<2>(instance);
    REQUIRE(p.valid);
    const Eigen::JacobiSVD<test::Mat> svd(test::Mat(p.F));
    CHECK(p.norm_F == Approx(svd.singularValues()(0)).epsilon(kRoundoffTolerance));
    const double g = instance.weights.error_bound / (std::sqrt(instance.weights.alpha_u) * instance.weights.range);
    CHECK(p.f == Approx(g * svd.singularValues()(0)).epsilon(kRoundoffTolerance));
    const Eigen::SelfAdjointEigenSolver<test::Mat> qw(test::Mat(p.Qw));
    CHECK(p.lambda_low == Approx(p.gamma_bar * qw.eigenvalues().maxCoeff()).epsilon(kRoundoffTolerance));
    // ω(λ) = γ̄Q_w + γ̄Q_w(λI − γ̄Q_w)⁻¹γ̄Q_w, here with a general inverse as the reference.
    for (double ratio : {1e-3, 0.5, 10.0}) {
      const double lambda = p.lambda_low * (1 + ratio);
      const test::Mat h = p.gamma_bar * test::Mat(p.Qw);
      const test::Mat reference = h + h * (lambda * test::Mat::Identity(9, 9) - h).inverse() * h;
      CHECK((test::Mat(p.Omega(lambda)) - reference).norm() <= 1e-10 * reference.norm());
      StackedState<2, double> v;
      for (int i = 0; i < 9; ++i) v(i) = std::sin(i + 1.0);
      CHECK((p.ApplyOmegaAtOffset(lambda - p.lambda_low, v) - reference * test::Vec(v)).norm() <=
            1e-10 * reference.norm() * v.norm());
    }
  }
}

TEST_CASE("MakePrediction rejects invalid weights without throwing", "[prediction]") {
  const StateMatrix<double> a = StateMatrix<double>::Identity();
  const InputMatrix<double> b = InputMatrix<double>::Ones();
  PredictionWeights<double> w;
  CHECK(MakePrediction<2, double>(a, b, w).valid);
  PredictionWeights<double> bad = w;
  bad.alpha_u = 1.0;
  CHECK_FALSE(MakePrediction<2, double>(a, b, bad).valid);
  bad = w;
  bad.W(0, 0) = std::nan("");
  CHECK_FALSE(MakePrediction<2, double>(a, b, bad).valid);
  bad = w;
  bad.W = -StateMatrix<double>::Identity();
  CHECK_FALSE(MakePrediction<2, double>(a, b, bad).valid);
  bad = w;
  bad.Q2.setZero();
  CHECK_FALSE(MakePrediction<2, double>(a, b, bad).valid);
}

}  // namespace
}  // namespace almmpc
