// Reduced tables (heading 0 only, rotated at lookup) and their proven certification:
// - the rotation agrees with LMI (19) solved directly at random headings;
// - the expansion of (19) used by the prover is (19), and the model enclosure encloses;
// - the proven bound is never below the true λ_max (10,000 random operating points);
// - a coarse table is refuted by a counterexample that a direct eigenvalue evaluation confirms,
//   and a fine one is proven;
// - anisotropic Q1 keeps the φ grid and says why; `almmpc.table/1` files still read.
#include <sys/wait.h>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <random>
#include <sstream>

#include <Eigen/Eigenvalues>
#include <catch2/catch.hpp>

#include "Example1CircleTable.hpp"
#include "codegen/codegen.h"
#include "offline/lmi/cell_proof.h"
#include "offline/scenario/input_error.h"
#include "offline/scenario/json_reader.h"
#include "offline/tables/certify.h"
#include "offline/tables/grid_driver.h"
#include "offline/tables/scenario_lmi.h"
#include "offline/tables/table_schedule.h"
#include "test_paths.h"

namespace almmpc {
namespace {

// Example 2's LMI parameters on a small (v_d, δ_d) grid: quick to solve and to prove.
Scenario SmallExample2(Axis speed, Axis steer) {
  Scenario s = LoadScenario(test::Example2());
  s.grid.speed_mps = speed;
  s.grid.steer_rad = steer;
  return s;
}

Table Solve(const Scenario& s, HeadingChoice heading = HeadingChoice::kAuto, int phi_points = 8) {
  GridOptions o;
  o.heading = heading;
  o.phi_points = phi_points;
  return SolveGrid(s, o);
}

Eigen::Matrix3d Rotation(double phi) {
  Eigen::Matrix3d p = Eigen::Matrix3d::Identity();
  p.topLeftCorner<2, 2>() << std::cos(phi), -std::sin(phi), std::sin(phi), std::cos(phi);
  return p;
}

double Rel(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) { return (a - b).norm() / b.norm(); }

}  // namespace

TEST_CASE("isotropic Q1 gives a reduced table: anisotropic Q1 keeps the phi grid and says why", "[reduced]") {
  const Scenario s = LoadScenario(test::Example1());
  const Table reduced = Solve(s);
  CHECK(reduced.heading == HeadingForm::kReduced);
  CHECK(reduced.NumPoints() == 1);  // Example 1: one point per (v_d, δ_d), and there is one
  CHECK(reduced.symmetry_residual <= kSymmetryTolerance);
  const Table gridded = Solve(s, HeadingChoice::kGridded, 12);
  CHECK(gridded.heading == HeadingForm::kGridded);
  CHECK(gridded.NumPoints() == 12);
  Scenario anisotropic = s;
  anisotropic.q1 = {1.0, 5.0, 1.0};
  const Table t = MakeTableSkeleton(anisotropic, 12, HeadingChoice::kAuto);
  CHECK(t.heading == HeadingForm::kGridded);
  CHECK(t.symmetry_residual > 1e-3);
  CHECK(t.heading_reason.find("does not commute") != std::string::npos);
  CHECK_THROWS_AS(MakeTableSkeleton(anisotropic, 12, HeadingChoice::kReduced), InputError);
}

TEST_CASE("the reduced lookup's rotation agrees with LMI (19) solved directly at random headings", "[reduced]") {
  const Scenario s = SmallExample2({0.15, 0.17, 2}, {0.2, 0.25, 2});
  Table t = Solve(s);
  REQUIRE(t.heading == HeadingForm::kReduced);
  t.certification = CertifyTable(t, {});
  REQUIRE(t.certification->certified);
  TableSchedule schedule(t);
  BarrierSolver solver;
  std::mt19937 rng(12);
  std::uniform_real_distribution<double> phi(-7, 7);
  double worst_rotation = 0, worst_direct = 0;
  for (int i = 0; i < 20; ++i) {
    const double heading = phi(rng);
    // At a grid node the lookup is the node's solution rotated; the direct solve at that
    // heading is the analytic centre there, which the symmetry maps to the same point.
    const OperatingPoint<double> node = t.GridPoint(i % 4);
    const OperatingPoint<double> op{heading, node.speed_mps, node.steer_rad};
    ScheduleEntry<double> e;
    REQUIRE(schedule.Lookup(op, &e) == ScheduleStatus::kOk);
    const Eigen::Matrix3d p = Rotation(heading);
    const LmiVariables& v0 = t.points[static_cast<std::size_t>(i % 4)].variables;
    worst_rotation = std::max({worst_rotation, Rel(e.W, p * v0.W() * p.transpose()), Rel(e.K, v0.K() * p.transpose())});
    const LmiSolution direct = SolveLmiAt(s, op, solver);
    REQUIRE(direct.status == LmiStatus::kFeasible);
    worst_direct = std::max(
        {worst_direct, Rel(e.W, direct.W), Rel(e.K, direct.K), std::abs(e.alpha_u - direct.alpha_u) / direct.alpha_u});
  }
  std::cout << "reduced lookup: rotation error " << worst_rotation << ", against direct solves " << worst_direct
            << "\n";
  CHECK(worst_rotation < 1e-13);  // the rotation itself: rounding only
  CHECK(worst_direct < 1e-6);     // what remains is the two solves' tolerance
}

TEST_CASE("the prover's expansion of LMI (19) is LMI (19), and the model enclosure encloses", "[reduced][proof]") {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  for (const char* discretization : {"euler", "zoh"}) {
    Scenario s = LoadScenario(test::Example2());
    s.vehicle.discretization =
        std::string(discretization) == "zoh" ? Discretization::kZeroOrderHold : Discretization::kEuler;
    const LmiParameters p = LmiParametersFromScenario(s);
    const LmiExpansion expansion = LmiExpansion::Build(p);
    for (int i = 0; i < 200; ++i) {
      const OperatingPoint<double> op{0.0, 0.2 + 0.15 * u(rng), 1.2 * u(rng)};
      std::array<double, kTableValues> x;
      for (double& xi : x) xi = u(rng);
      const Eigen::Matrix3d a = ErrorModelA(op, p.vehicle);
      const Eigen::Matrix<double, 3, 2> b = ErrorModelB(op, p.vehicle);
      Eigen::VectorXd xv = Eigen::Map<Eigen::VectorXd>(x.data(), kTableValues);
      const Eigen::MatrixXd direct = LmiMatrix(p, op, UnpackLmiVariables(xv, Multiplier::kScalar));
      CHECK((expansion.Evaluate(a, b, x) - direct).cwiseAbs().maxCoeff() <= 1e-13 * (1 + direct.cwiseAbs().maxCoeff()));
      // A random box around op contains op's model.
      const double v0 = op.speed_mps - 0.05 * std::abs(u(rng)), v1 = op.speed_mps + 0.05 * std::abs(u(rng));
      const double d0 = op.steer_rad - 0.2 * std::abs(u(rng)), d1 = op.steer_rad + 0.2 * std::abs(u(rng));
      const ModelEnclosure m = EncloseModel(p, v0, v1, d0, d1);
      for (int k = 0; k < 9; ++k) CHECK((m.a_lo[k] <= a(k / 3, k % 3) && a(k / 3, k % 3) <= m.a_hi[k]));
      for (int k = 0; k < 6; ++k) CHECK((m.b_lo[k] <= b(k / 2, k % 2) && b(k / 2, k % 2) <= m.b_hi[k]));
    }
  }
}

TEST_CASE("the proven bound is never below the true lambda_max (10,000 random operating points)", "[reduced][proof]") {
  const Scenario s = SmallExample2({0.08, 0.22, 3}, {-0.9, 0.9, 4});
  const Table t = Solve(s);
  const LmiExpansion expansion = LmiExpansion::Build(t.lmi);
  const std::vector<double> values = t.InterpolationValues();
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0, 1);
  int points = 0, boxes = 0;
  double tightest = std::numeric_limits<double>::infinity();
  while (points < 10000) {
    const int c_v = static_cast<int>(u(rng) * 2), c_d = static_cast<int>(u(rng) * 3);
    CellData cell;
    cell.v0 = t.speed.min + (t.speed.max - t.speed.min) * c_v / 2;
    cell.v1 = t.speed.min + (t.speed.max - t.speed.min) * (c_v + 1) / 2;
    cell.d0 = t.steer.min + (t.steer.max - t.steer.min) * c_d / 3;
    cell.d1 = t.steer.min + (t.steer.max - t.steer.min) * (c_d + 1) / 3;
    for (int corner = 0; corner < 4; ++corner) {
      const int point = TablePointIndex(0, c_v + (corner & 1), c_d + (corner >> 1), 1, t.steer.points);
      for (int k = 0; k < kTableValues; ++k)
        cell.node[corner][k] = values[static_cast<std::size_t>(point * kTableValues + k)];
    }
    // A random sub-box, from the whole cell down to 1/256 of it along each axis.
    const double width = std::pow(0.5, static_cast<int>(u(rng) * 9));
    const double f0 = u(rng) * (1 - width), g0 = u(rng) * (1 - width);
    const BoxBound b = BoundBox(expansion, t.lmi, cell, f0, f0 + width, g0, g0 + width);
    if (!b.bounded) continue;
    ++boxes;
    for (int k = 0; k < 20; ++k, ++points) {
      const double f = f0 + width * u(rng), g = g0 + width * u(rng);
      const std::array<double, kTableValues> x = cell.At(f, g);
      Eigen::VectorXd xv = Eigen::Map<const Eigen::VectorXd>(x.data(), kTableValues);
      const double truth = LmiMaxEigenvalue(t.lmi, cell.OpAt(f, g), UnpackLmiVariables(xv, Multiplier::kScalar));
      REQUIRE(truth <= b.bound);
      tightest = std::min(tightest, (b.bound - truth) / std::abs(truth));
    }
  }
  std::cout << "bound vs true lambda_max: " << points << " points in " << boxes
            << " bounded boxes, tightest relative gap " << tightest << "\n";
}

TEST_CASE("a coarse reduced table is refuted by a verified counterexample: a fine one is proven", "[reduced][proof]") {
  // Two speeds far apart and two steering angles across the whole range: the interpolation of
  // the corner solutions leaves the feasible set between them.
  const Table coarse = Solve(SmallExample2({0.065, 0.6, 2}, {-1.05, 1.05, 2}));
  const TableCertification c = CertifyTable(coarse, {});
  CHECK(c.method == CertificationMethod::kProven);
  CHECK_FALSE(c.certified);
  REQUIRE(c.counterexample.has_value());
  const std::vector<double> values = coarse.InterpolationValues();
  const std::vector<std::uint8_t> feasible = coarse.FeasibleFlags();
  const LmiVariables v = InterpolateVariables(coarse, values, feasible, *c.counterexample, Interpolation::kLinear);
  const double direct = LmiMaxEigenvalue(coarse.lmi, *c.counterexample, v);
  std::cout << "coarse table: counterexample at v=" << c.counterexample->speed_mps
            << " delta=" << c.counterexample->steer_rad << ", lambda_max " << direct << "\n";
  CHECK(direct > -coarse.margin);
  CHECK(direct == Approx(c.counterexample_max_eig).epsilon(1e-9));
  // The same heading-rotated point fails as well: the symmetry carries counterexamples too.
  OperatingPoint<double> rotated = *c.counterexample;
  rotated.heading_rad = 2.0;
  CHECK(LmiMaxEigenvalue(coarse.lmi, rotated,
                         InterpolateVariables(coarse, values, feasible, rotated, Interpolation::kLinear)) ==
        Approx(direct).epsilon(1e-6));

  const Table fine = Solve(SmallExample2({0.15, 0.17, 2}, {0.2, 0.25, 2}));
  const TableCertification p = CertifyTable(fine, {});
  CHECK(p.method == CertificationMethod::kProven);
  CHECK(p.certified);
  CHECK(p.undecided_cells == 0);
  CHECK_FALSE(p.counterexample.has_value());
  CHECK(p.worst_max_eig <= -fine.margin);
  // The proven bound is an upper bound: sampling the cell never finds more.
  CertifyOptions sampled;
  sampled.method = CertificationMethod::kSampled;
  sampled.subdivisions = 8;
  const TableCertification q = CertifyTable(fine, sampled);
  CHECK(q.worst_max_eig <= p.worst_max_eig);
  // proven is refused where it does not apply
  CertifyOptions cubic;
  cubic.method = CertificationMethod::kProven;
  cubic.interpolation = Interpolation::kCubic;
  CHECK_THROWS_AS(CertifyTable(fine, cubic), InputError);
}

TEST_CASE("reduced tables round-trip: almmpc.table/1 files still read as gridded", "[reduced][table]") {
  Table t = Solve(SmallExample2({0.15, 0.17, 2}, {0.2, 0.25, 2}));
  t.certification = CertifyTable(t, {});
  const std::string bytes = SerializeTable(t);
  const Table back = ParseTable(ParseJsonText(bytes, "t.json"), "t.json");
  CHECK(back.heading == HeadingForm::kReduced);
  CHECK(SerializeTable(back) == bytes);
  CHECK(back.certification->method == CertificationMethod::kProven);

  // A v1 file: the schema before the reduced form (no heading keys, sampled certificate).
  Table g = Solve(LoadScenario(test::Example1()), HeadingChoice::kGridded, 8);
  g.certification = CertifyTable(g, {});
  nlohmann::json j = TableToJson(g);
  j["schema"] = kTableSchemaV1;
  for (const char* key : {"heading", "heading_reason", "symmetry_residual"}) j["grid"].erase(key);
  j["certification"].erase("method");
  const Table v1 = ParseTable(j, "v1.json");
  CHECK(v1.heading == HeadingForm::kGridded);
  CHECK(v1.phi_points == 8);
  // A reduced table that claims several headings is refused.
  nlohmann::json bad = TableToJson(t);
  bad["grid"]["phi_points"] = 4;
  CHECK_THROWS_AS(ParseTable(bad, "bad.json"), InputError);
}

TEST_CASE("almmpc lookup prints what the generated header's Lookup returns", "[reduced][cli]") {
  const std::string dir = (std::filesystem::temp_directory_path() / "almmpc_lookup_test").string();
  std::filesystem::create_directories(dir);
  const std::string table = dir + "/table.json";
  REQUIRE(std::system((std::string(ALMMPC_CLI) + " grid --config " + test::Example1() + " --out " + table +
                       " --threads 1 >/dev/null 2>&1")
                          .c_str()) == 0);
  for (double phi : {0.0, 0.7, -2.5, 9.1}) {
    const std::string out = dir + "/lookup.json";
    std::ostringstream command;
    command.precision(17);
    command << ALMMPC_CLI << " lookup --table " << table << " --phi=" << phi << " > " << out;
    REQUIRE(std::system(command.str().c_str()) == 0);
    std::ifstream in(out);
    const nlohmann::json j = nlohmann::json::parse(in);
    const Example1CircleTable::Result r =
        Example1CircleTable::Lookup(phi, Example1CircleTable::kSpeedMin, Example1CircleTable::kSteerMin);
    REQUIRE(r.valid);
    CHECK(j["valid"].get<bool>());
    for (int i = 0; i < 3; ++i)
      for (int k = 0; k < 3; ++k) CHECK(j["W"][i][k].get<double>() == r.W[i * 3 + k]);
    for (int i = 0; i < 2; ++i)
      for (int k = 0; k < 3; ++k) CHECK(j["K"][i][k].get<double>() == r.K[i * 3 + k]);
    CHECK(j["alpha_u"].get<double>() == r.alpha_u);
    CHECK(j["max_eig"].get<double>() == r.max_eig);
    CHECK(j["nu"].get<double>() == r.x[kValueNu]);
    CHECK(j["Sbar"][1][2].get<double>() == r.x[kValueSbar + 5]);
    CHECK_FALSE(j["clamped"].get<bool>());
  }
  // The same table without its certificate: the entry is printed, `valid` is false, exit 4.
  {
    std::ifstream in(table);
    nlohmann::json uncertified = nlohmann::json::parse(in);
    REQUIRE(uncertified.contains("certification"));
    uncertified.erase("certification");
    std::ofstream(dir + "/uncertified.json") << uncertified.dump();
    const int status = std::system((std::string(ALMMPC_CLI) + " lookup --table " + dir +
                                    "/uncertified.json --phi 0.7 > " + dir + "/lookup.json 2>/dev/null")
                                       .c_str());
    REQUIRE(WIFEXITED(status));
    CHECK(WEXITSTATUS(status) == 4);
    std::ifstream printed(dir + "/lookup.json");
    const nlohmann::json j = nlohmann::json::parse(printed);
    CHECK(j["certified"] == false);
    CHECK(j["valid"] == false);
  }
  // Bad input: one line, exit 2.
  const int status =
      std::system((std::string(ALMMPC_CLI) + " lookup --table " + dir + "/missing.json >/dev/null 2>&1").c_str());
  CHECK(WEXITSTATUS(status) == 2);
  std::filesystem::remove_all(dir);
}

TEST_CASE("generated headers carry the library's lookup verbatim, and the reduced ones are small",
          "[reduced][codegen]") {
  std::ifstream in(test::SourcePath("online/table_interpolation.h"));
  std::stringstream source;
  source << in.rdbuf();
  REQUIRE(source.str().size() > 1000);
  for (int phi_points : {1, 24}) {
    Table t = Solve(LoadScenario(test::Example1()), phi_points == 1 ? HeadingChoice::kReduced : HeadingChoice::kGridded,
                    phi_points);
    t.certification = CertifyTable(t, {});
    REQUIRE(t.certification->certified);
    CodegenOptions o;
    o.name = "T";
    o.scalar = GeneratedScalar::kFloat;
    const std::string header = GenerateTableHeader(t, o);
    CHECK(header.find(source.str()) != std::string::npos);  // the same text: the two cannot diverge
    std::cout << "Example 1 " << ToString(t.heading) << " (" << t.NumPoints() << " points): float data "
              << t.NumPoints() * (kTableValues * 4 + 1) + t.NumCells() * 4 << " bytes, header " << header.size()
              << " bytes\n";
  }
}

}  // namespace almmpc
