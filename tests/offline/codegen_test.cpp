// Generated tables: the lookup equals the certified interpolation, wraps periodically, clamps
// with a flag, and approximates LMI (19) solved at off-grid points within the interpolation
// error bound of its grid.
#include "codegen/codegen.h"

#include <algorithm>
#include <cfloat>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <random>

#include <Eigen/Eigenvalues>

#include <limits>

#include <catch2/catch.hpp>

#include "Example1CircleTable.hpp"
#include "Example2FigureEightTable.hpp"
#include "offline/scenario/input_error.h"
#include "offline/tables/certify.h"
#include "offline/tables/grid_driver.h"
#include "offline/tables/table_schedule.h"
#include "online/generated_schedule.h"
#include "test_paths.h"

namespace almmpc {
namespace {

// phi_points = 1: the reduced table (as committed in generated/); otherwise gridded in heading.
Table Example1Table(int phi_points) {
  const Scenario s = LoadScenario(test::Example1());
  GridOptions o;
  o.heading = phi_points == 1 ? HeadingChoice::kReduced : HeadingChoice::kGridded;
  o.phi_points = phi_points;
  Table t = SolveGrid(s, o);
  t.certification = CertifyTable(t, {});
  return t;
}

double RelativeError(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) { return (a - b).norm() / b.norm(); }

}  // namespace

TEST_CASE("the generated lookup equals the certified interpolation (Example 1)", "[codegen]") {
  // The committed header was generated from exactly this grid (the drift test checks it).
  const Table grid = Example1Table(Example1CircleTable::kPhiPoints);
  TableSchedule table(grid);
  GeneratedSchedule<Example1CircleTable> generated;
  // An independent reference, written here from the definitions: Example 1's table is reduced
  // (one node at heading 0; v_d and δ_d are single points), so the values at φ are the node's
  // rotated by P(φ) = blkdiag(R(φ), 1): W̄ = P W̄₀ Pᵀ, S̄ = S̄₀ Pᵀ, ν′ and m unchanged; then
  // W = W̄⁻¹ (Eigen's inverse, not the lookup's adjugate), K = S̄ W̄⁻¹, α_u = Δ_u² ν′/(m M_u²).
  REQUIRE(grid.heading == HeadingForm::kReduced);
  REQUIRE(grid.points.size() == 1);
  const LmiVariables& node = grid.points[0].variables;
  auto reference = [&](double heading, Eigen::Matrix3d* w, Eigen::Matrix<double, 2, 3>* k, double* alpha) {
    Eigen::Matrix3d p = Eigen::Matrix3d::Identity();
    p.topLeftCorner<2, 2>() << std::cos(heading), -std::sin(heading), std::sin(heading), std::cos(heading);
    *w = (p * node.Wbar * p.transpose()).inverse();
    *k = node.Sbar * p.transpose() * *w;
    *alpha = grid.lmi.error_bound * grid.lmi.error_bound * node.nu / (node.m * grid.lmi.range * grid.lmi.range);
  };
  double worst_reference = 0;
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> phi(-10, 10);
  const double speed = Example1CircleTable::kSpeedMin, steer = Example1CircleTable::kSteerMin;
  double worst = 0;
  for (int i = 0; i < 1000 + Example1CircleTable::kPhiPoints; ++i) {
    const double heading =
        i < Example1CircleTable::kPhiPoints ? 2 * M_PI * i / Example1CircleTable::kPhiPoints : phi(rng);
    ScheduleEntry<double> a, b;
    REQUIRE(table.Lookup({heading, speed, steer}, &a) == ScheduleStatus::kOk);
    REQUIRE(generated.Lookup({heading, speed, steer}, &b) == ScheduleStatus::kOk);
    worst = std::max(
        {worst, RelativeError(b.W, a.W), RelativeError(b.K, a.K), std::abs(b.alpha_u - a.alpha_u) / a.alpha_u});
    CHECK(b.max_eig == a.max_eig);
    CHECK(b.max_eig < 0);
    Eigen::Matrix3d w;
    Eigen::Matrix<double, 2, 3> k;
    double alpha = 0;
    reference(heading, &w, &k, &alpha);
    worst_reference =
        std::max({worst_reference, RelativeError(b.W, w), RelativeError(b.K, k), std::abs(b.alpha_u - alpha) / alpha});
  }
  std::cout << "generated vs table schedule: worst relative difference " << worst
            << "; generated vs the independent rotation of the node: " << worst_reference << "\n";
  // Same arithmetic in the same order; only W = W̄⁻¹ (adjugate vs Cholesky) differs in rounding.
  CHECK(worst < 1e-13);
  // The reference differs in the rotation's arithmetic and in the inverse only.
  CHECK(worst_reference < 1e-11);
}

TEST_CASE("the generated lookup reproduces grid points exactly and wraps periodically", "[codegen]") {
  using T = Example1CircleTable;
  const double speed = T::kSpeedMin, steer = T::kSteerMin;
  for (int i = 0; i < T::kPhiPoints; ++i) {
    const double phi = 2 * M_PI * i / T::kPhiPoints;
    const auto r = T::Lookup(phi, speed, steer);
    REQUIRE(r.valid);
    // α_u from the stored ν′, m at the node, exactly.
    const double nu = T::kValues[static_cast<std::size_t>(i) * 14 + 12],
                 m = T::kValues[static_cast<std::size_t>(i) * 14 + 13];
    CHECK(r.alpha_u == T::kErrorBound * T::kErrorBound * nu / (m * T::kRange * T::kRange));
    const auto wrapped = T::Lookup(phi + 2 * M_PI, speed, steer);
    const auto negative = T::Lookup(phi - 4 * M_PI, speed, steer);
    for (int k = 0; k < 9; ++k) {
      CHECK(wrapped.W[k] == Approx(r.W[k]).epsilon(1e-12));
      CHECK(negative.W[k] == Approx(r.W[k]).epsilon(1e-12));
    }
  }
  // Far from 0 the reduction phi mod 2π loses about log10(|φ|/2π) digits.
  const auto near = T::Lookup(0.3, speed, steer);
  const auto far = T::Lookup(0.3 + 2 * M_PI * 1e5, speed, steer);
  REQUIRE(far.valid);
  for (int k = 0; k < 9; ++k) CHECK(far.W[k] == Approx(near.W[k]).epsilon(1e-8));
  // The wrap point itself: 0 and 2π give the first node. Bit for bit on a gridded table; a
  // reduced table rotates by the wrapped angle, 2π − fl(2π) ≠ 0, so a few ulp there.
  CHECK(T::Lookup(0.0, speed, steer).W[0] ==
        Approx(T::Lookup(2 * M_PI, speed, steer).W[0]).epsilon(8 * std::numeric_limits<double>::epsilon()));
}

TEST_CASE("outside the speed/steer grid the generated lookup clamps and raises the flag", "[codegen]") {
  using T = Example2FigureEightTable;
  const double v_mid = 0.5 * (T::kSpeedMin + T::kSpeedMax), d_mid = 0.1;
  const auto inside = T::Lookup(1.0, v_mid, d_mid);
  REQUIRE(inside.valid);
  CHECK_FALSE(inside.clamped);
  CHECK_FALSE(T::Lookup(1.0, T::kSpeedMin, T::kSteerMax).clamped);  // edges belong to the grid
  for (auto [v, d] : {std::pair{T::kSpeedMax + 0.05, d_mid}, std::pair{T::kSpeedMin - 0.01, d_mid},
                      std::pair{v_mid, T::kSteerMax + 0.2}, std::pair{v_mid, T::kSteerMin - 0.2}}) {
    const auto r = T::Lookup(1.0, v, d);
    CHECK(r.valid);
    CHECK(r.clamped);
    // Clamping means the edge value, not an extrapolation.
    const auto edge =
        T::Lookup(1.0, std::clamp(v, T::kSpeedMin, T::kSpeedMax), std::clamp(d, T::kSteerMin, T::kSteerMax));
    for (int k = 0; k < 9; ++k) CHECK(r.W[k] == edge.W[k]);
  }
  // The circle's table has constant speed and steer axes: any other value is flagged.
  CHECK(Example1CircleTable::Lookup(0.0, 0.3, Example1CircleTable::kSteerMin).clamped);
  // Non-finite input: no entry.
  CHECK_FALSE(T::Lookup(std::nan(""), v_mid, d_mid).valid);
  CHECK_FALSE(T::Lookup(1.0, INFINITY, d_mid).valid);
}

TEST_CASE("far outside the grid the generated lookup clamps its cell too (fuzzing regression)",
          "[codegen][validation]") {
  // fuzz_step found CellOf converting u ≈ 7e300 to int before clamping (undefined; on x86 a
  // negative cell index and a read outside kCellMaxEig).
  using T = Example2FigureEightTable;
  for (auto [v, d] : {std::pair{1e300, 0.1}, std::pair{-1e300, 0.1}, std::pair{0.1, 1e300}, std::pair{0.1, -1e300},
                      std::pair{DBL_MAX, DBL_MAX}}) {
    INFO("speed " << v << " steer " << d);
    const auto r = T::Lookup(1.0, v, d);
    const auto edge =
        T::Lookup(1.0, std::clamp(v, T::kSpeedMin, T::kSpeedMax), std::clamp(d, T::kSteerMin, T::kSteerMax));
    CHECK(r.valid);
    CHECK(r.clamped);
    CHECK(r.max_eig == edge.max_eig);
    CHECK(r.max_eig < 0);
  }
}

TEST_CASE("the generated lookup against LMI (19) solved at 1,000 off-grid points", "[codegen][ipopt]") {
  // Two forms on the same headings: the committed (reduced) header, exact in heading up to
  // the solver's tolerance, and a 72-heading gridded table, within its interpolation bound.
  using T = Example1CircleTable;
  static_assert(T::kHeading == HeadingForm::kReduced, "generated/ holds the reduced Example 1 table");
  const Scenario s = LoadScenario(test::Example1());
  const Table t = Example1Table(72);
  TableSchedule gridded(t);
  double worst_reduced_w = 0, worst_reduced_alpha = 0;
  // An analytic bound, not one estimated from the table: by the heading symmetry (docs/design.md
  // §4) the exact W̄(φ) is P(φ) W̄₀ P(φ)ᵀ, with P(φ) = exp(φG), G the generator of the rotation of
  // (x, y). So W̄''(φ) = P (G²W̄₀ + 2GW̄₀Gᵀ + W̄₀G²ᵀ) Pᵀ has a constant Frobenius norm, and linear
  // interpolation over cells of width h errs by at most h²/8 of it. Each node is itself a solve
  // of its own, off P(φ_i)W̄₀P(φ_i)ᵀ by the solver's tolerance: that deviation, measured at the
  // nodes, adds to the bound. ν′ (m = 1 here) is invariant in φ: only the nodes' spread remains.
  // W = W̄⁻¹ amplifies a relative error ε in W̄ to at most κε/(1 − κε).
  const double h = 2 * M_PI / t.phi_points;
  const LmiVariables& origin = t.points[0].variables;
  REQUIRE(t.points[0].op.heading_rad == 0.0);
  Eigen::Matrix3d g = Eigen::Matrix3d::Zero();
  g(0, 1) = -1;
  g(1, 0) = 1;
  const Eigen::Matrix3d second =
      g * g * origin.Wbar + 2 * g * origin.Wbar * g.transpose() + origin.Wbar * (g * g).transpose();
  double node_wbar = 0, node_nu = 0, kappa = 0;
  for (int i = 0; i < t.phi_points; ++i) {
    const TablePoint& point = t.points[static_cast<std::size_t>(i)];
    const double c = std::cos(point.op.heading_rad), sn = std::sin(point.op.heading_rad);
    Eigen::Matrix3d p = Eigen::Matrix3d::Identity();
    p.topLeftCorner<2, 2>() << c, -sn, sn, c;
    node_wbar = std::max(node_wbar, RelativeError(point.variables.Wbar, p * origin.Wbar * p.transpose()));
    node_nu = std::max(node_nu, std::abs(point.variables.nu - origin.nu) / origin.nu);
    // κ in the Frobenius norm, the norm of the errors (κ_F ≥ κ₂, so the bound holds in it).
    kappa = std::max(kappa, point.variables.Wbar.norm() * point.variables.Wbar.inverse().norm());
  }
  REQUIRE(origin.m == 1.0);
  const double wbar_bound = h * h / 8 * second.norm() / origin.Wbar.norm() + node_wbar;
  const double nu_bound = node_nu;
  const double w_bound = kappa * wbar_bound / (1 - kappa * wbar_bound);
  // The off-grid solves below carry the solver's tolerance too (the reduced form's checks).
  constexpr double kSolverTolerance = 1e-7;
  std::mt19937 rng(1000);
  std::uniform_real_distribution<double> phi(0, 2 * M_PI);
  std::vector<double> headings(1000);
  for (double& p : headings) p = phi(rng);
  std::sort(headings.begin(), headings.end());
  BarrierSolver solver;
  std::optional<LmiVariables> previous;
  double previous_phi = 0, worst_w = 0, worst_alpha = 0, sum_w = 0;
  for (double heading : headings) {
    const OperatingPoint<double> op = s.DefaultOperatingPoint(heading);
    std::optional<LmiVariables> warm;
    if (previous) warm = RotateLmiVariables(*previous, heading - previous_phi);
    const LmiSolution exact = SolveLmi(AssembleLmi(t.lmi, op), {}, solver, warm ? &*warm : nullptr);
    REQUIRE(exact.status == LmiStatus::kFeasible);
    previous = exact.variables;
    previous_phi = heading;
    const auto r = T::Lookup(heading, op.speed_mps, op.steer_rad);
    REQUIRE(r.valid);
    Eigen::Matrix3d w;
    for (int k = 0; k < 9; ++k) w(k / 3, k % 3) = r.W[k];
    worst_reduced_w = std::max(worst_reduced_w, RelativeError(w, exact.W));
    worst_reduced_alpha = std::max(worst_reduced_alpha, std::abs(r.alpha_u - exact.alpha_u) / exact.alpha_u);
    ScheduleEntry<double> g;
    REQUIRE(gridded.Lookup(op, &g) == ScheduleStatus::kOk);
    const double ew = RelativeError(g.W, exact.W);
    worst_w = std::max(worst_w, ew);
    sum_w += ew;
    worst_alpha = std::max(worst_alpha, std::abs(g.alpha_u - exact.alpha_u) / exact.alpha_u);
  }
  std::cout << "gridded (72 points, linear) vs almmpc lmi at 1000 off-grid headings: max rel W error " << worst_w
            << " (mean " << sum_w / 1000 << ", bound " << w_bound << "), max rel alpha_u error " << worst_alpha
            << " (bound " << nu_bound << ")\n";
  std::cout << "generated reduced (1 point) vs almmpc lmi at the same headings: max rel W error " << worst_reduced_w
            << ", max rel alpha_u error " << worst_reduced_alpha << "\n";
  CHECK(worst_w <= w_bound + kSolverTolerance);
  CHECK(worst_alpha <= nu_bound + kSolverTolerance);
  CHECK(worst_reduced_w <= 1e-7);  // the rotation is exact: the solver's tolerance remains
  CHECK(worst_reduced_alpha <= 1e-7);
}

TEST_CASE("a generated cubic table, compiled now, equals the certified cubic interpolation", "[codegen][cubic]") {
  // Catmull-Rom needs a finer grid than linear to certify on Example 1; 96 headings do.
  Table t = Example1Table(96);
  CertifyOptions cubic;
  cubic.interpolation = Interpolation::kCubic;
  t.certification = CertifyTable(t, cubic);
  REQUIRE(t.certification->certified);
  CodegenOptions o;
  o.name = "CubicTable";
  o.interpolation = Interpolation::kCubic;
  o.table_hash = "test";
  const std::string dir =
      (std::filesystem::temp_directory_path() / ("almmpc-cubic-" + std::to_string(::getpid()))).string();
  std::filesystem::create_directories(dir);
  {
    std::ofstream(dir + "/CubicTable.hpp") << GenerateTableHeader(t, o);
    std::ofstream(dir + "/main.cpp")
        << "#include <cstdio>\n#include \"CubicTable.hpp\"\nint main() {\n"
           "  for (int i = 0; i < 500; ++i) {\n"
           "    const auto r = CubicTable::Lookup(0.0137 * i - 1.0, CubicTable::kSpeedMin, CubicTable::kSteerMin);\n"
           "    std::printf(\"%d %.17g %.17g %.17g\\n\", r.valid, r.W[0], r.W[4], r.alpha_u);\n  }\n}\n";
  }
  const std::string command = "g++ -std=c++17 -O2 -Wall -Wextra -Werror -fno-exceptions -fno-rtti -I" + dir + " " +
                              dir + "/main.cpp -o " + dir + "/lookup && " + dir + "/lookup > " + dir + "/out.txt";
  REQUIRE(std::system(command.c_str()) == 0);
  TableSchedule library(t, Interpolation::kCubic);
  std::ifstream in(dir + "/out.txt");
  double worst = 0;
  for (int i = 0; i < 500; ++i) {
    int valid = 0;
    double w00 = 0, w11 = 0, alpha = 0;
    REQUIRE(static_cast<bool>(in >> valid >> w00 >> w11 >> alpha));
    ScheduleEntry<double> e;
    REQUIRE(library.Lookup({0.0137 * i - 1.0, t.speed.min, t.steer.min}, &e) == ScheduleStatus::kOk);
    CHECK(valid == 1);
    worst = std::max({worst, std::abs(w00 - e.W(0, 0)) / std::abs(e.W(0, 0)),
                      std::abs(w11 - e.W(1, 1)) / std::abs(e.W(1, 1)), std::abs(alpha - e.alpha_u) / e.alpha_u});
  }
  std::cout << "generated cubic vs library cubic (500 headings): worst relative difference " << worst << "\n";
  CHECK(worst < 1e-13);
  std::filesystem::remove_all(dir);
}

TEST_CASE("codegen refuses what it must not emit", "[codegen][validation]") {
  Table t = Example1Table(8);  // gridded and too coarse: not certified
  CodegenOptions o;
  o.name = "T";
  CHECK_THROWS_AS(GenerateTableHeader(t, o), InputError);
  t = Example1Table(24);
  o.name = "9bad";
  CHECK_THROWS_AS(GenerateTableHeader(t, o), InputError);
  o.name = "Good";
  o.interpolation = Interpolation::kCubic;  // certified for linear only
  CHECK_THROWS_AS(GenerateTableHeader(t, o), InputError);
  o.interpolation = Interpolation::kLinear;
  const std::string a = GenerateTableHeader(t, o), b = GenerateTableHeader(t, o);
  CHECK(a == b);
  CHECK(a.find("DO NOT EDIT") == 3);
  CHECK(a.find("#include <vector>") == std::string::npos);
}

TEST_CASE("codegen --config emits the delay identifier for a delay, by default over [0.5 d, 1.5 d]",
          "[codegen][identifier]") {
  Scenario s = LoadScenario(test::Example1());
  const Table t = Example1Table(24);
  CodegenOptions o;
  o.name = "Good";
  const std::string plain = GenerateControllerHeader(s, t, o, "s.json");
  CHECK(plain.find("kIdentifyDelay = false") != std::string::npos);
  CHECK(plain.find("actuator_identifier.h") == std::string::npos);
  CHECK(plain.find("ActuatorDelayIdentifier") == std::string::npos);
  s.actuator.input_delay_s = 0.1;
  const std::string by_default = GenerateControllerHeader(s, t, o, "s.json");
  CHECK(by_default.find("kIdentifyDelay = true") != std::string::npos);
  CHECK(by_default.find("kInputDelayLowS = 0.05") != std::string::npos);
  CHECK(by_default.find("kInputDelayHighS = 0.15") != std::string::npos);
  s.input_delay_range_s = std::array<double, 2>{0.1, 0.1};  // the told delay alone
  const std::string told = GenerateControllerHeader(s, t, o, "s.json");
  CHECK(told.find("kIdentifyDelay = false") != std::string::npos);
  CHECK(told.find("ActuatorDelayIdentifier") == std::string::npos);
  s.input_delay_range_s = std::array<double, 2>{0.05, 0.2};
  const std::string identifying = GenerateControllerHeader(s, t, o, "s.json");
  CHECK(identifying.find("kIdentifyDelay = true") != std::string::npos);
  CHECK(identifying.find("#include \"online/actuator_identifier.h\"") != std::string::npos);
  CHECK(identifying.find("ActuatorDelayIdentifier<Scalar> identifier{Actuator(), kInputDelayLowS, kInputDelayHighS,") !=
        std::string::npos);
  CHECK(identifying.find("kInputDelayLowS = 0.05") != std::string::npos);
  CHECK(identifying.find("kInputDelayHighS = 0.2") != std::string::npos);
}

}  // namespace almmpc
