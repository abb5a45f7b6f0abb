#include "offline/tables/table.h"

#include <cmath>
#include <cstdio>
#include <map>
#include <set>

#include <Eigen/Cholesky>

#include "offline/scenario/input_error.h"
#include "offline/scenario/json_output.h"
#include "offline/scenario/json_reader.h"
#include "offline/tables/scenario_lmi.h"

namespace almmpc {
namespace {

nlohmann::json AxisJson(const TableAxis<double>& a) { return {{"min", a.min}, {"max", a.max}, {"points", a.points}}; }

TableAxis<double> ReadTableAxis(JsonReader r) {
  TableAxis<double> a;
  a.min = r.Number(
      "min", [](double) { return true; }, "finite");
  a.max = r.Number(
      "max", [&](double v) { return v >= a.min; }, "must be >= min");
  a.points = static_cast<int>(r.Integer("points", 1, 100000));
  if (a.points > 1 && !(a.max > a.min)) r.Fail("max", "must be > min for an axis of several points");
  r.RejectUnknownKeys();
  return a;
}

LmiStatus ParseStatus(JsonReader& r, const std::string& key) {
  const std::string s = r.Enum(key, {"feasible", "infeasible", "failed"});
  return s == "feasible" ? LmiStatus::kFeasible : s == "infeasible" ? LmiStatus::kInfeasible : LmiStatus::kFailed;
}

Eigen::MatrixXd ReadMatrix(JsonReader& r, const std::string& key, int rows, int cols) {
  const nlohmann::json& m = r.Raw(key);
  const std::string shape = std::to_string(rows) + "x" + std::to_string(cols);
  if (!m.is_array() || static_cast<int>(m.size()) != rows)
    r.Fail(key, "expected a " + shape + " matrix (array of rows)");
  Eigen::MatrixXd out(rows, cols);
  for (int i = 0; i < rows; ++i) {
    if (!m[i].is_array() || static_cast<int>(m[i].size()) != cols) r.Fail(key, "expected a " + shape + " matrix");
    for (int j = 0; j < cols; ++j) {
      if (!m[i][j].is_number() || !std::isfinite(m[i][j].get<double>())) {
        r.Fail(key, "entry (" + std::to_string(i) + "," + std::to_string(j) + ") is not a finite number");
      }
      out(i, j) = m[i][j].get<double>();
    }
  }
  return out;
}

}  // namespace

std::string ToString(HeadingForm heading) { return heading == HeadingForm::kReduced ? "reduced" : "gridded"; }

std::string ToString(CertificationMethod method) {
  return method == CertificationMethod::kProven ? "proven" : "sampled";
}

double HeadingSymmetryResidual(const LmiParameters& params, const OperatingPoint<double>& op) {
  // A generic point: every entry of W̄ and S̄ nonzero and distinct, W̄ positive definite.
  LmiVariables x;
  x.Wbar << 1.3, 0.21, -0.17, 0.21, 0.9, 0.11, -0.17, 0.11, 1.1;
  x.Sbar << 0.31, -0.23, 0.47, -0.19, 0.37, -0.29;
  x.nu = 2.3;
  x.m = 1.7;
  OperatingPoint<double> op0 = op;
  op0.heading_rad = 0;
  const Eigen::MatrixXd m0 = LmiMatrix(params, op0, x);
  const double scale = m0.cwiseAbs().maxCoeff();
  double worst = 0;
  for (double theta : {0.7, 2.1, 4.4}) {
    OperatingPoint<double> op_theta = op0;
    op_theta.heading_rad = theta;
    const Eigen::Matrix3d p = HeadingRotation(theta);
    Eigen::MatrixXd t = Eigen::MatrixXd::Identity(kLmiSize, kLmiSize);
    for (int b : {0, 1, 2, 4})
      t.block<3, 3>(kLmiBlockOffset[static_cast<std::size_t>(b)], kLmiBlockOffset[static_cast<std::size_t>(b)]) = p;
    const Eigen::MatrixXd rotated = LmiMatrix(params, op_theta, RotateLmiVariables(x, theta));
    worst = std::max(worst, (rotated - t * m0 * t.transpose()).cwiseAbs().maxCoeff() / scale);
  }
  return worst;
}

TableView<double> Table::View(const std::vector<double>& values, const std::vector<std::uint8_t>& feasible,
                              const std::vector<double>* cell_max_eig, Interpolation scheme) const {
  TableView<double> v;
  v.values = values.data();
  v.feasible = feasible.data();
  v.cell_max_eig = cell_max_eig && !cell_max_eig->empty() ? cell_max_eig->data() : nullptr;
  v.heading = heading;
  v.phi_points = phi_points;
  v.speed = speed;
  v.steer = steer;
  v.scheme = scheme;
  v.error_bound = lmi.error_bound;
  v.range = lmi.range;
  return v;
}

std::string ToString(Interpolation interpolation) {
  return interpolation == Interpolation::kLinear ? "linear" : "cubic";
}

Interpolation ParseInterpolation(const std::string& text) {
  if (text == "linear") return Interpolation::kLinear;
  if (text == "cubic") return Interpolation::kCubic;
  throw InputError("interp: \"" + text + "\" is not one of \"linear\", \"cubic\"");
}

int Table::NumChunks() const {
  const int per_row = (phi_points + kTableChunkSize - 1) / kTableChunkSize;
  return per_row * speed.points * steer.points;
}

long Table::NumCells() const {
  auto cells = [](const TableAxis<double>& a) { return a.points == 1 ? 1L : a.points - 1L; };
  return phi_points * cells(speed) * cells(steer);
}

OperatingPoint<double> Table::GridPoint(int index) const {
  const int i_phi = index % phi_points;
  const int rest = index / phi_points;
  const int i_steer = rest % steer.points;
  const int i_speed = rest / steer.points;
  auto value = [](const TableAxis<double>& a, int i) {
    return a.points == 1 ? a.min : a.min + (a.max - a.min) * i / (a.points - 1);
  };
  return {2 * M_PI * i_phi / phi_points, value(speed, i_speed), value(steer, i_steer)};
}

std::vector<double> Table::InterpolationValues() const {
  std::vector<double> values(static_cast<std::size_t>(NumPoints()) * kTableValues, 0.0);
  for (const TablePoint& p : points) {
    const Eigen::VectorXd x = PackLmiVariables(p.variables, Multiplier::kScalar);
    for (int k = 0; k < kTableValues; ++k) values[static_cast<std::size_t>(p.index) * kTableValues + k] = x[k];
  }
  return values;
}

std::vector<std::uint8_t> Table::FeasibleFlags() const {
  std::vector<std::uint8_t> flags(static_cast<std::size_t>(NumPoints()), 0);
  for (const TablePoint& p : points) flags[static_cast<std::size_t>(p.index)] = p.status == LmiStatus::kFeasible;
  return flags;
}

Table MakeTableSkeleton(const Scenario& scenario, int phi_points, HeadingChoice heading) {
  Table t;
  t.scenario_name = scenario.name;
  t.parameters = LmiParametersJson(scenario);
  t.scenario_hash = Fnv1a64Hex(t.parameters.dump());
  t.lmi = LmiParametersFromScenario(scenario);
  t.margin = scenario.lmi.margin;
  t.objective = scenario.lmi.objective;
  t.phi_points = phi_points;
  const OperatingPoint<double> op0 = scenario.DefaultOperatingPoint(0.0);
  if (scenario.grid.speed_mps) {
    t.speed = {scenario.grid.speed_mps->min, scenario.grid.speed_mps->max, scenario.grid.speed_mps->points};
  } else {
    t.speed = {op0.speed_mps, op0.speed_mps, 1};
  }
  if (scenario.grid.steer_rad) {
    t.steer = {scenario.grid.steer_rad->min, scenario.grid.steer_rad->max, scenario.grid.steer_rad->points};
  } else {
    t.steer = {op0.steer_rad, op0.steer_rad, 1};
  }
  t.symmetry_residual = HeadingSymmetryResidual(t.lmi, {0.0, t.speed.max, t.steer.max});
  const bool symmetric = t.symmetry_residual <= kSymmetryTolerance;
  char q1[96];
  std::snprintf(q1, sizeof q1, "Q1 = diag(%g, %g, %g)", t.lmi.q1[0], t.lmi.q1[1], t.lmi.q1[2]);
  if (heading == HeadingChoice::kReduced && !symmetric) {
    throw InputError("heading: \"reduced\" needs Q1 to commute with the heading rotation; " + std::string(q1) +
                     " does not (Q1[0] != Q1[1]; symmetry residual " + std::to_string(t.symmetry_residual) + ")");
  }
  if (heading == HeadingChoice::kGridded) {
    t.heading = HeadingForm::kGridded;
    t.heading_reason = "gridded on request";
  } else if (symmetric) {
    t.heading = HeadingForm::kReduced;
    t.heading_reason = std::string(q1) + " commutes with the heading rotation: heading 0 solved, rotated at lookup";
  } else {
    t.heading = HeadingForm::kGridded;
    t.heading_reason = std::string(q1) + " does not commute with the heading rotation (Q1[0] != Q1[1])";
  }
  if (t.heading == HeadingForm::kReduced) t.phi_points = 1;
  return t;
}

nlohmann::json TableToJson(const Table& t) {
  nlohmann::json j;
  j["schema"] = kTableSchema;
  j["scenario"] = {{"name", t.scenario_name}, {"hash", t.scenario_hash}, {"parameters", t.parameters}};
  j["grid"] = {{"phi_points", t.phi_points},
               {"speed_mps", AxisJson(t.speed)},
               {"steer_rad", AxisJson(t.steer)},
               {"chunk_size", kTableChunkSize},
               {"heading", ToString(t.heading)},
               {"heading_reason", t.heading_reason},
               {"symmetry_residual", t.symmetry_residual}};
  if (t.shard) j["shard"] = {{"index", t.shard->first}, {"count", t.shard->second}};
  nlohmann::json points = nlohmann::json::array();
  for (const TablePoint& p : t.points) {
    nlohmann::json q;
    q["index"] = p.index;
    q["phi_rad"] = p.op.heading_rad;
    q["speed_mps"] = p.op.speed_mps;
    q["steer_rad"] = p.op.steer_rad;
    q["status"] = ToString(p.status);
    q["Wbar"] = MatrixToJson(p.variables.Wbar);
    q["Sbar"] = MatrixToJson(p.variables.Sbar);
    q["nu"] = p.variables.nu;
    q["multiplier_m"] = p.variables.m;
    q["max_eig"] = p.max_eig;
    q["iterations"] = p.iterations;
    if (p.status == LmiStatus::kFeasible) {
      q["W"] = MatrixToJson(p.variables.W());
      q["K"] = MatrixToJson(p.variables.K());
      q["alpha_u"] = p.variables.AlphaU(t.lmi);
    }
    points.push_back(std::move(q));
  }
  j["points"] = std::move(points);
  if (t.certification) {
    const TableCertification& c = *t.certification;
    j["certification"] = {{"certified", c.certified},
                          {"method", ToString(c.method)},
                          {"subdivisions", c.subdivisions},
                          {"interp", ToString(c.interpolation)},
                          {"worst_max_eig", c.worst_max_eig},
                          {"worst_at",
                           {{"phi_rad", c.worst_at.heading_rad},
                            {"speed_mps", c.worst_at.speed_mps},
                            {"steer_rad", c.worst_at.steer_rad}}},
                          {"checked_points", c.checked_points},
                          {"cell_max_eig", c.cell_max_eig}};
    if (c.method == CertificationMethod::kProven) {
      j["certification"]["max_depth"] = c.max_depth;
      j["certification"]["undecided_cells"] = c.undecided_cells;
      j["certification"]["worst_cell"] = c.worst_cell;
      if (c.counterexample) {
        j["certification"]["counterexample"] = {{"phi_rad", c.counterexample->heading_rad},
                                                {"speed_mps", c.counterexample->speed_mps},
                                                {"steer_rad", c.counterexample->steer_rad},
                                                {"max_eig", c.counterexample_max_eig}};
      }
    }
  }
  return j;
}

std::string SerializeTable(const Table& table) { return TableToJson(table).dump(1) + "\n"; }

namespace {

double Finite(JsonReader& r, const std::string& key) {
  return r.Number(
      key, [](double) { return true; }, "finite");
}

// scenario: the name, the hash and the LMI parameters the table was solved for.
void ReadTableScenario(JsonReader sc, const std::string& source, Table* t) {
  t->scenario_name = sc.String("name");
  t->scenario_hash = sc.String("hash");
  t->parameters = sc.Raw("parameters");
  if (Fnv1a64Hex(t->parameters.dump()) != t->scenario_hash) {
    sc.Fail("hash", "does not match scenario.parameters (the table was edited or corrupted)");
  }
  JsonReader pr(t->parameters, source, "scenario.parameters");
  auto positive = [](double v) { return v > 0; };
  t->lmi.vehicle.sample_time_s = pr.Number("sample_time_s", positive, "must be > 0");
  t->lmi.vehicle.wheelbase_m = pr.Number("wheelbase_m", positive, "must be > 0");
  t->lmi.vehicle.discretization = pr.Enum("discretization", {"euler", "zoh"}, "euler") == "euler"
                                      ? Discretization::kEuler
                                      : Discretization::kZeroOrderHold;
  const auto q1 = pr.Numbers("Q1", 3, positive, "must be > 0");
  const auto q2 = pr.Numbers("Q2", 2, positive, "must be > 0");
  for (int i = 0; i < 3; ++i) t->lmi.q1[i] = q1[i];
  for (int i = 0; i < 2; ++i) t->lmi.q2[i] = q2[i];
  t->lmi.error_bound = pr.Number("error_bound", positive, "must be > 0");
  if (pr.Has("input_units")) {
    const auto units = pr.Numbers("input_units", 2, positive, "must be > 0");
    t->lmi.input_units = {units[0], units[1]};
  }
  t->lmi.range = pr.Number(
      "range", [&](double v) { return v > t->lmi.error_bound; }, "must be > error_bound");
  t->lmi.gamma_bar = pr.Number(
      "success_probability", [](double v) { return v > 0 && v < 1; }, "must be in (0, 1)");
  t->lmi.multiplier = ParseMultiplier(pr.Enum("multiplier", {"identity", "scalar"}));
  t->objective = ParseLmiObjective(pr.Enum("objective", {"analytic-center", "max-margin", "min-alpha"}));
  t->margin = pr.Number(
      "margin", [](double v) { return v >= 0 && v < 1; }, "must be in [0, 1)");
  pr.RejectUnknownKeys();
  sc.RejectUnknownKeys();
}

// grid: the heading form (a v1 table is gridded) and the three axes.
void ReadTableGrid(JsonReader g, bool v1, Table* t) {
  if (!v1) {
    t->heading = g.Enum("heading", {"reduced", "gridded"}) == "reduced" ? HeadingForm::kReduced : HeadingForm::kGridded;
    t->heading_reason = g.String("heading_reason");
    t->symmetry_residual = g.Number(
        "symmetry_residual", [](double v) { return v >= 0; }, "must be >= 0");
    if (t->heading == HeadingForm::kReduced && !(t->symmetry_residual <= kSymmetryTolerance)) {
      g.Fail("symmetry_residual", "a reduced table needs the heading symmetry (residual <= 1e-12)");
    }
  } else {
    t->heading_reason = "almmpc.table/1 (gridded)";
  }
  const bool reduced = t->heading == HeadingForm::kReduced;
  t->phi_points = static_cast<int>(g.Integer("phi_points", reduced ? 1 : 2, reduced ? 1 : kMaxGridPoints));
  t->speed = ReadTableAxis(g.Object("speed_mps"));
  t->steer = ReadTableAxis(g.Object("steer_rad"));
  const auto chunk = g.Integer("chunk_size", 1, 100000);
  if (chunk != kTableChunkSize) g.Fail("chunk_size", "must be " + std::to_string(kTableChunkSize));
  if (t->speed.points == 1 && !(t->speed.min > 0)) g.Fail("speed_mps", "v_d must be > 0");
  if (std::abs(t->steer.min) >= 1.5 || std::abs(t->steer.max) >= 1.5)
    g.Fail("steer_rad", "|δ_d| must be below 1.5 rad");
  if (t->speed.min <= 0) g.Fail("speed_mps", "v_d must be > 0");
  if (static_cast<long>(t->phi_points) * t->speed.points * t->steer.points > 10000000)
    g.Fail("phi_points", "grid too large");
  g.RejectUnknownKeys();
}

// A feasible point must be one: W̄ symmetric positive definite, 0 < α_u < 1, m = 1 for the
// identity multiplier, and λ_max ≤ −margin.
void CheckFeasiblePoint(JsonReader& q, const Table& t, const TablePoint& p) {
  if ((p.variables.Wbar - p.variables.Wbar.transpose()).cwiseAbs().maxCoeff() != 0) q.Fail("Wbar", "not symmetric");
  Eigen::LLT<Eigen::Matrix3d> llt(p.variables.Wbar);
  if (llt.info() != Eigen::Success) q.Fail("Wbar", "not positive definite");
  if (!(p.variables.m > 0) || !(p.variables.nu > 0) || !(p.variables.nu < p.variables.m * t.lmi.NuBoundPerM())) {
    q.Fail("nu", "violates 0 < alpha_u < 1 (or m <= 0)");
  }
  if (t.lmi.multiplier == Multiplier::kIdentity && p.variables.m != 1.0)
    q.Fail("multiplier_m", "must be 1 for the identity multiplier");
  if (!(p.max_eig <= -t.margin)) q.Fail("max_eig", "a feasible point must have max_eig <= -margin");
}

// One point of points[]: after `previous` in index order, at its grid point's coordinates.
TablePoint ReadTablePoint(JsonReader q, const Table& t, int previous) {
  TablePoint p;
  p.index = static_cast<int>(q.Integer("index", 0, t.NumPoints() - 1));
  if (p.index <= previous) q.Fail("index", "points must be in increasing index order (duplicate or reordered point)");
  p.op.heading_rad = Finite(q, "phi_rad");
  p.op.speed_mps = q.Number(
      "speed_mps", [](double v) { return v > 0; }, "must be > 0");
  p.op.steer_rad = q.Number(
      "steer_rad", [](double v) { return std::abs(v) < 1.5; }, "|δ_d| < 1.5");
  const OperatingPoint<double> expected = t.GridPoint(p.index);
  if (std::abs(p.op.heading_rad - expected.heading_rad) > 1e-12 ||
      std::abs(p.op.speed_mps - expected.speed_mps) > 1e-12 || std::abs(p.op.steer_rad - expected.steer_rad) > 1e-12) {
    q.Fail("index", "coordinates do not match grid point " + std::to_string(p.index));
  }
  p.status = ParseStatus(q, "status");
  p.variables.Wbar = ReadMatrix(q, "Wbar", 3, 3);
  p.variables.Sbar = ReadMatrix(q, "Sbar", 2, 3);
  p.variables.nu = Finite(q, "nu");
  p.variables.m = Finite(q, "multiplier_m");
  p.max_eig = Finite(q, "max_eig");
  p.iterations = static_cast<int>(q.Integer("iterations", 0, INT32_MAX));
  if (q.Has("W")) ReadMatrix(q, "W", 3, 3);
  if (q.Has("K")) ReadMatrix(q, "K", 2, 3);
  if (q.Has("alpha_u"))
    q.Number(
        "alpha_u", [](double v) { return v > 0 && v < 1; }, "must be in (0, 1)");
  q.RejectUnknownKeys();
  if (p.status == LmiStatus::kFeasible) CheckFeasiblePoint(q, t, p);
  return p;
}

void ReadTablePoints(JsonReader& top, const std::string& source, Table* t) {
  const nlohmann::json& points = top.Raw("points");
  if (!points.is_array()) top.Fail("points", "expected an array");
  int previous = -1;
  for (std::size_t i = 0; i < points.size(); ++i) {
    t->points.push_back(
        ReadTablePoint(JsonReader(points[i], source, "points[" + std::to_string(i) + "]"), *t, previous));
    previous = t->points.back().index;
  }
  if (!t->shard && static_cast<int>(t->points.size()) != t->NumPoints()) {
    top.Fail("points", "has " + std::to_string(t->points.size()) + " points, the grid needs " +
                           std::to_string(t->NumPoints()) + " (truncated table?)");
  }
}

// certification.cell_max_eig: one finite entry per cell, none above worst_max_eig. A certificate
// that does not fit its table is damaged: codegen and the table schedule index cell_max_eig by
// cell.
void ReadCellBounds(JsonReader& c, const Table& t, TableCertification* cert) {
  const nlohmann::json& cells = c.Raw("cell_max_eig");
  if (!cells.is_array()) c.Fail("cell_max_eig", "expected an array");
  for (const auto& v : cells) {
    if (!v.is_number() || !std::isfinite(v.get<double>())) c.Fail("cell_max_eig", "entries must be finite numbers");
    cert->cell_max_eig.push_back(v.get<double>());
  }
  if (static_cast<long>(cert->cell_max_eig.size()) != t.NumCells()) {
    c.Fail("cell_max_eig", "has " + std::to_string(cert->cell_max_eig.size()) + " entries, the grid has " +
                               std::to_string(t.NumCells()) + " cells");
  }
  for (std::size_t i = 0; i < cert->cell_max_eig.size(); ++i) {
    if (cert->cell_max_eig[i] > cert->worst_max_eig) {
      c.Fail("cell_max_eig", "entry " + std::to_string(i) + " exceeds worst_max_eig (damaged certificate)");
    }
  }
}

// The keys of a proven certificate: depth, undecided cells, the worst cell, a counterexample.
void ReadProofFields(JsonReader& c, const Table& t, TableCertification* cert) {
  cert->max_depth = static_cast<int>(c.Integer("max_depth", 0, 64));
  cert->undecided_cells = c.Integer("undecided_cells", 0, t.NumCells());
  cert->worst_cell = static_cast<int>(c.Integer("worst_cell", 0, t.NumCells() - 1));
  if (!c.Has("counterexample")) return;
  JsonReader ce = c.Object("counterexample");
  OperatingPoint<double> op;
  op.heading_rad = Finite(ce, "phi_rad");
  op.speed_mps = ce.Number(
      "speed_mps", [](double v) { return v > 0; }, "must be > 0");
  op.steer_rad = ce.Number(
      "steer_rad", [](double v) { return std::abs(v) < 1.5; }, "|δ_d| < 1.5");
  cert->counterexample_max_eig = ce.Number(
      "max_eig", [&](double v) { return v > -t.margin; }, "must be > -margin");
  cert->counterexample = op;
  ce.RejectUnknownKeys();
  if (cert->certified) c.Fail("counterexample", "a certified table cannot have a counterexample");
}

// certification: `certified` must be what the cells say.
TableCertification ReadCertification(JsonReader c, const Table& t) {
  TableCertification cert;
  cert.certified = c.Raw("certified").is_boolean() ? c.Raw("certified").get<bool>()
                                                   : (c.Fail("certified", "expected a boolean"), false);
  cert.method = c.Enum("method", {"sampled", "proven"}, "sampled") == "proven" ? CertificationMethod::kProven
                                                                               : CertificationMethod::kSampled;
  const bool proven = cert.method == CertificationMethod::kProven;
  cert.subdivisions = c.Integer("subdivisions", proven ? 0 : 1, proven ? INT64_MAX : kMaxSubdivisions);
  cert.interpolation = ParseInterpolation(c.Enum("interp", {"linear", "cubic"}));
  cert.worst_max_eig = Finite(c, "worst_max_eig");
  JsonReader at = c.Object("worst_at");
  cert.worst_at.heading_rad = Finite(at, "phi_rad");
  cert.worst_at.speed_mps = Finite(at, "speed_mps");
  cert.worst_at.steer_rad = Finite(at, "steer_rad");
  at.RejectUnknownKeys();
  cert.checked_points = static_cast<long>(c.Integer("checked_points", 0, INT64_MAX));
  ReadCellBounds(c, t, &cert);
  if (cert.certified != (cert.worst_max_eig <= -t.margin)) {
    c.Fail("certified", std::string(cert.certified ? "true" : "false") + " contradicts worst_max_eig " +
                            std::to_string(cert.worst_max_eig) + " and margin " + std::to_string(t.margin));
  }
  if (proven) ReadProofFields(c, t, &cert);
  c.RejectUnknownKeys();
  return cert;
}

}  // namespace

Table ParseTable(const nlohmann::json& document, const std::string& source) {
  Table t;
  JsonReader top(document, source, "");
  const std::string schema = top.String("schema");
  if (schema != kTableSchema && schema != kTableSchemaV1) {
    top.Fail("schema", "\"" + schema + "\" is not \"" + kTableSchema + "\" (or \"" + kTableSchemaV1 + "\")");
  }
  ReadTableScenario(top.Object("scenario"), source, &t);
  ReadTableGrid(top.Object("grid"), schema == kTableSchemaV1, &t);
  if (top.Has("shard")) {
    JsonReader sh = top.Object("shard");
    const int count = static_cast<int>(sh.Integer("count", 1, 100000));
    const int index = static_cast<int>(sh.Integer("index", 0, count - 1));
    t.shard = std::make_pair(index, count);
    sh.RejectUnknownKeys();
  }
  ReadTablePoints(top, source, &t);
  if (top.Has("certification")) t.certification = ReadCertification(top.Object("certification"), t);
  top.RejectUnknownKeys();
  return t;
}

Table LoadTable(const std::string& path) { return ParseTable(ParseJsonText(ReadInputFile(path, "table"), path), path); }

void SaveTable(const Table& table, const std::string& path) { WriteFileAtomically(path, SerializeTable(table)); }

namespace {

// A parameter of LmiParametersJson as the scenario file spells its key.
std::string ScenarioKey(const std::string& parameter) {
  static const std::map<std::string, std::string> kKeys = {{"wheelbase_m", "vehicle.wheelbase_m"},
                                                           {"Q1", "weights.Q1"},
                                                           {"Q2", "weights.Q2"},
                                                           {"error_bound", "quantizer.error_bound"},
                                                           {"range", "quantizer.range"},
                                                           {"success_probability", "dropout.success_probability"},
                                                           {"multiplier", "lmi.multiplier"},
                                                           {"objective", "lmi.objective"},
                                                           {"margin", "lmi.margin"}};
  const auto it = kKeys.find(parameter);
  return it == kKeys.end() ? parameter : it->second;
}

// A parameter's value in LmiParametersJson, with the default an omitted one stands for.
std::string ParameterValue(const nlohmann::json& parameters, const std::string& key) {
  if (parameters.contains(key)) return parameters[key].dump();
  return key == "discretization" ? "\"euler\"" : "absent";
}

// "weights.Q1 [1.0,1.0,1.0] in the table, [1.0,2.0,1.0] in the scenario; …" for each parameter
// whose value differs (empty when none does).
std::string ParameterDifferences(const nlohmann::json& table, const nlohmann::json& scenario) {
  std::set<std::string> keys;
  for (const auto& item : table.items()) keys.insert(item.key());
  for (const auto& item : scenario.items()) keys.insert(item.key());
  std::string list;
  for (const std::string& key : keys) {
    const std::string in_table = ParameterValue(table, key), in_scenario = ParameterValue(scenario, key);
    if (in_table == in_scenario) continue;
    list += (list.empty() ? "" : "; ") + ScenarioKey(key) + " " + in_table + " in the table, " + in_scenario +
            " in the scenario";
  }
  return list;
}

}  // namespace

void CheckTableMatchesScenario(const Table& table, const Scenario& scenario, const std::string& source) {
  const nlohmann::json parameters = LmiParametersJson(scenario);
  const std::string hash = Fnv1a64Hex(parameters.dump());
  if (hash == table.scenario_hash) return;
  // The hash is the check; the table's stored parameters say which of them differ.
  const std::string differences = ParameterDifferences(table.parameters, parameters);
  if (!differences.empty())
    throw InputError(source + ": scenario.hash: table was solved for other LMI parameters: " + differences);
  throw InputError(source + ": scenario.hash: table was solved for other LMI parameters (hash " + table.scenario_hash +
                   ", this scenario's is " + hash + ")");
}

}  // namespace almmpc
