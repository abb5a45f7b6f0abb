// LMI (19): the assembled matrix against the formula, block by block, and its affine structure.
#include "offline/lmi/lmi_problem.h"

#include <random>

#include <catch2/catch.hpp>

#include "offline/scenario/scenario.h"
#include "offline/tables/scenario_lmi.h"
#include "test_paths.h"

namespace almmpc {
namespace {

// Entries are sums of a few products of O(1..100) numbers: rounding stays far below this.
constexpr double kAssemblyTolerance = 1e-12;

LmiVariables RandomVariables(std::mt19937& rng, bool random_m) {
  std::uniform_real_distribution<double> u(-1, 1);
  LmiVariables v;
  Eigen::Matrix3d r;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) r(i, j) = u(rng);
  v.Wbar = r * r.transpose() + 0.1 * Eigen::Matrix3d::Identity();
  v.Wbar = (0.5 * (v.Wbar + v.Wbar.transpose())).eval();  // exactly symmetric
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 3; ++j) v.Sbar(i, j) = u(rng);
  v.nu = 1 + 50 * (u(rng) + 1);
  v.m = random_m ? 0.5 + (u(rng) + 1) : 1.0;
  return v;
}

}  // namespace

TEST_CASE("LMI (19) blocks match the formula of Theorem 1 with the multiplier extension", "[lmi]") {
  const Scenario scenario = LoadScenario(test::Example1());
  std::mt19937 rng(19);
  std::uniform_real_distribution<double> angle(-M_PI, M_PI);
  for (Multiplier multiplier : {Multiplier::kIdentity, Multiplier::kScalar}) {
    LmiParameters p = LmiParametersFromScenario(scenario);
    p.multiplier = multiplier;
    for (int trial = 0; trial < 20; ++trial) {
      const OperatingPoint<double> op{angle(rng), 0.1 + 0.3 * (angle(rng) + M_PI) / (2 * M_PI),
                                      0.5 * angle(rng) / M_PI};
      const LmiVariables v = RandomVariables(rng, multiplier == Multiplier::kScalar);
      const Eigen::MatrixXd m = LmiMatrix(p, op, v);
      // Independent construction of the blocks, written out from (19).
      const double g = p.gamma_bar, gt = 1 / (g * (1 - g));
      Eigen::Matrix3d a = Eigen::Matrix3d::Identity();
      a(0, 2) = -op.speed_mps * p.vehicle.sample_time_s * std::sin(op.heading_rad);
      a(1, 2) = op.speed_mps * p.vehicle.sample_time_s * std::cos(op.heading_rad);
      Eigen::Matrix<double, 3, 2> b = Eigen::Matrix<double, 3, 2>::Zero();
      const double t = p.vehicle.sample_time_s, l = p.vehicle.wheelbase_m;
      b << t * std::cos(op.heading_rad), 0, t * std::sin(op.heading_rad), 0, t * std::tan(op.steer_rad) / l,
          t * op.speed_mps / (l * std::cos(op.steer_rad) * std::cos(op.steer_rad));
      const Eigen::Matrix3d bb = b * b.transpose();
      CHECK((m - m.transpose()).norm() == 0.0);
      CHECK((m.block(0, 0, 3, 3) + v.Wbar).norm() < kAssemblyTolerance);
      CHECK((m.block(3, 0, 3, 3) - (a * v.Wbar + g * b * v.Sbar)).norm() < kAssemblyTolerance);
      CHECK((m.block(3, 3, 3, 3) + (v.Wbar - v.m * g * g * bb)).norm() < kAssemblyTolerance);
      CHECK((m.block(6, 0, 3, 3) - b * v.Sbar).norm() < kAssemblyTolerance);
      CHECK((m.block(6, 3, 3, 3) - v.m * g * bb).norm() < kAssemblyTolerance);
      CHECK((m.block(6, 6, 3, 3) + (gt * v.Wbar - v.m * bb)).norm() < kAssemblyTolerance);
      CHECK((m.block(9, 0, 2, 3) - v.Sbar).norm() < kAssemblyTolerance);
      CHECK((m.block(9, 9, 2, 2) + Eigen::Vector2d(1 / p.q2[0], 1 / p.q2[1]).asDiagonal().toDenseMatrix()).norm() <
            kAssemblyTolerance);
      CHECK((m.block(11, 0, 3, 3) - v.Wbar).norm() < kAssemblyTolerance);
      CHECK(
          (m.block(11, 11, 3, 3) + Eigen::Vector3d(1 / p.q1[0], 1 / p.q1[1], 1 / p.q1[2]).asDiagonal().toDenseMatrix())
              .norm() < kAssemblyTolerance);
      CHECK((m.block(14, 0, 2, 3) - v.Sbar).norm() < kAssemblyTolerance);
      CHECK((m.block(14, 14, 2, 2) + v.nu * Eigen::Matrix2d::Identity()).norm() < kAssemblyTolerance);
      // Structural zeros.
      CHECK(m.block(9, 3, 2, 6).norm() == 0.0);
      CHECK(m.block(11, 3, 3, 8).norm() == 0.0);
      CHECK(m.block(14, 3, 2, 11).norm() == 0.0);
    }
  }
}

TEST_CASE("the affine data M0 + sum x_i M_i reproduces the formula", "[lmi]") {
  const Scenario scenario = LoadScenario(test::Example1());
  std::mt19937 rng(7);
  for (Multiplier multiplier : {Multiplier::kIdentity, Multiplier::kScalar}) {
    LmiParameters p = LmiParametersFromScenario(scenario);
    p.multiplier = multiplier;
    const OperatingPoint<double> op{0.7, 0.4, std::atan(0.25)};
    const LmiProblem problem = AssembleLmi(p, op);
    REQUIRE(problem.NumVariables() == NumLmiVariables(multiplier));
    for (int trial = 0; trial < 10; ++trial) {
      const LmiVariables v = RandomVariables(rng, multiplier == Multiplier::kScalar);
      const Eigen::VectorXd x = PackLmiVariables(v, multiplier);
      CHECK((problem.lmi.Evaluate(x) - LmiMatrix(p, op, v)).norm() < kAssemblyTolerance);
      CHECK((problem.wbar.Evaluate(x) - v.Wbar).norm() < kAssemblyTolerance);
      const LmiVariables back = UnpackLmiVariables(x, multiplier);
      CHECK((back.Wbar - v.Wbar).norm() == 0.0);
      CHECK((back.Sbar - v.Sbar).norm() == 0.0);
      CHECK(back.nu == v.nu);
      CHECK(back.m == v.m);
    }
  }
}

TEST_CASE("B_k carries the T/l factor of the erratum: Example 1's printed values", "[model]") {
  const Scenario scenario = LoadScenario(test::Example1());
  const OperatingPoint<double> op = scenario.DefaultOperatingPoint(0.0);
  const Eigen::Matrix<double, 3, 2> b = ErrorModelB(op, scenario.vehicle);
  const Eigen::Matrix3d a = ErrorModelA(op, scenario.vehicle);
  // The paper's Example 1 matrices: A(2,3) = 0.04 cos φ, B(3,1) = 0.125, B(3,2) = 0.2125.
  CHECK(a(1, 2) == Approx(0.04).epsilon(1e-14));
  CHECK(b(2, 0) == Approx(0.125).epsilon(1e-14));
  CHECK(b(2, 1) == Approx(0.2125).epsilon(1e-14));
  CHECK(b(0, 0) == Approx(0.1).epsilon(1e-14));
}

}  // namespace almmpc
