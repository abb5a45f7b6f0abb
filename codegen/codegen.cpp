#include "codegen/codegen.h"

#include <cctype>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "offline/input_error.h"

namespace almmpc {
namespace {

// Numbers printed to round-trip: 17 significant digits for double, 9 for float.
std::string Number(double v, GeneratedScalar scalar) {
  char buffer[64];
  if (scalar == GeneratedScalar::kDouble) {
    std::snprintf(buffer, sizeof buffer, "%.17g", v);
  } else {
    std::snprintf(buffer, sizeof buffer, "%.9gf", static_cast<double>(static_cast<float>(v)));
  }
  std::string s = buffer;
  // Make integers look like floating literals ("1" → "1.0", "1f" → "1.0f").
  const bool is_float = scalar == GeneratedScalar::kFloat;
  const std::string digits = is_float ? s.substr(0, s.size() - 1) : s;
  if (digits.find_first_of(".eEn") == std::string::npos) s = digits + ".0" + (is_float ? "f" : "");
  return s;
}

void CheckIdentifier(const std::string& name) {
  bool ok = !name.empty() && (std::isalpha(static_cast<unsigned char>(name[0])) || name[0] == '_');
  for (char c : name) ok = ok && (std::isalnum(static_cast<unsigned char>(c)) || c == '_');
  if (!ok) throw InputError("--name: \"" + name + "\" is not a C++ identifier");
}

// The lookup, written once for both scalar types. It mirrors online/table_interpolation.h
// operation by operation (the certifier's scheme), so that double results agree bit for bit.
constexpr const char* kLookupBody = R"CPP(
  /// Result of a lookup. `valid` is false when no certified entry exists there.
  struct Result {
    Scalar W[9];      ///< W = W̄⁻¹, row-major 3×3 (terminal weight).
    Scalar alpha_u;   ///< quantiser parameter, 0 < α_u < 1.
    Scalar K[6];      ///< K = S̄W̄⁻¹, row-major 2×3 (certified gain).
    Scalar max_eig;   ///< certified worst λ_max of LMI (19) over the cell (< 0).
    bool clamped;     ///< (v_d, δ_d) outside the table: the nearest edge was used.
    bool valid;
  };

  /// W, α_u, K and the cell's certificate at (φ_d periodic, v_d, δ_d clamped).
  static Result Lookup(Scalar phi_rad, Scalar speed_mps, Scalar steer_rad) noexcept {
    Result r{};
    if (!(std::isfinite(phi_rad) && std::isfinite(speed_mps) && std::isfinite(steer_rad))) return r;
    Stencil sp = PhiStencil(phi_rad);
    Stencil sv = AxisStencil(speed_mps, kSpeedMin, kSpeedMax, kSpeedPoints);
    Stencil sd = AxisStencil(steer_rad, kSteerMin, kSteerMax, kSteerPoints);
    Scalar x[14] = {};
    bool uncertified = false;
    for (int a = 0; a < sv.count; ++a) {
      for (int b = 0; b < sd.count; ++b) {
        for (int c = 0; c < sp.count; ++c) {
          const Scalar w = sv.weight[a] * sd.weight[b] * sp.weight[c];
          if (w == Scalar(0)) continue;
          const int point = (sv.index[a] * kSteerPoints + sd.index[b]) * kPhiPoints + sp.index[c];
          if (!kFeasible[static_cast<Index>(point)]) uncertified = true;
          for (int k = 0; k < 14; ++k) x[k] += w * kValues[static_cast<Index>(point) * 14 + static_cast<Index>(k)];
        }
      }
    }
    r.clamped = sv.clamped || sd.clamped;
    // W̄ (symmetric, from its upper triangle) must be positive definite (leading minors).
    const Scalar a00 = x[0], a01 = x[1], a02 = x[2], a11 = x[3], a12 = x[4], a22 = x[5];
    const Scalar c00 = a11 * a22 - a12 * a12, c01 = a02 * a12 - a01 * a22, c02 = a01 * a12 - a02 * a11;
    const Scalar det = a00 * c00 + a01 * c01 + a02 * c02;
    if (uncertified || !(a00 > Scalar(0)) || !(a00 * a11 - a01 * a01 > Scalar(0)) || !(det > Scalar(0))) return r;
    const Scalar c11 = a00 * a22 - a02 * a02, c12 = a01 * a02 - a00 * a12, c22 = a00 * a11 - a01 * a01;
    const Scalar inv[9] = {c00 / det, c01 / det, c02 / det, c01 / det, c11 / det, c12 / det, c02 / det, c12 / det, c22 / det};
    for (int k = 0; k < 9; ++k) r.W[k] = inv[k];
    for (int i = 0; i < 2; ++i)
      for (int j = 0; j < 3; ++j)
        r.K[i * 3 + j] = x[6 + i * 3] * inv[j] + x[7 + i * 3] * inv[3 + j] + x[8 + i * 3] * inv[6 + j];
    r.alpha_u = kErrorBound * kErrorBound * x[12] / (x[13] * kRange * kRange);
    r.max_eig = kCellMaxEig[static_cast<Index>(CellIndex(phi_rad, speed_mps, steer_rad))];
    bool finite = std::isfinite(r.alpha_u);
    for (int k = 0; k < 9; ++k) finite = finite && std::isfinite(r.W[k]);
    for (int k = 0; k < 6; ++k) finite = finite && std::isfinite(r.K[k]);
    r.valid = finite && r.alpha_u > Scalar(0) && r.alpha_u < Scalar(1);
    return r;
  }

 private:
  struct Stencil {
    int count;
    int index[4];
    Scalar weight[4];
    bool clamped;
  };

  static void CatmullRom(Scalar f, Scalar w[4]) noexcept {
    const Scalar f2 = f * f, f3 = f2 * f;
    w[0] = (-f3 + Scalar(2) * f2 - f) / Scalar(2);
    w[1] = (Scalar(3) * f3 - Scalar(5) * f2 + Scalar(2)) / Scalar(2);
    w[2] = (Scalar(-3) * f3 + Scalar(4) * f2 + f) / Scalar(2);
    w[3] = (f3 - f2) / Scalar(2);
  }

  static Stencil PhiStencil(Scalar phi_rad) noexcept {
    Stencil s{};
    const Scalar two_pi = Scalar(2) * Scalar(3.14159265358979323846);
    Scalar u = phi_rad / two_pi;
    u = (u - std::floor(u)) * Scalar(kPhiPoints);
    int i0 = static_cast<int>(std::floor(u));
    Scalar f = u - Scalar(i0);
    if (i0 >= kPhiPoints) i0 = kPhiPoints - 1, f = Scalar(1);
    if (i0 < 0) i0 = 0, f = Scalar(0);
    if (!kCubic) {
      s.count = 2;
      s.index[0] = i0;
      s.index[1] = (i0 + 1) % kPhiPoints;
      s.weight[0] = Scalar(1) - f;
      s.weight[1] = f;
    } else {
      s.count = 4;
      CatmullRom(f, s.weight);
      for (int k = 0; k < 4; ++k) s.index[k] = ((i0 - 1 + k) % kPhiPoints + kPhiPoints) % kPhiPoints;
    }
    return s;
  }

  static Stencil AxisStencil(Scalar value, Scalar min, Scalar max, int n) noexcept {
    Stencil s{};
    if (n <= 1) {
      s.count = 1;
      s.index[0] = 0;
      s.weight[0] = Scalar(1);
      s.clamped = !(std::fabs(value - min) <= Scalar(1e-9) * (Scalar(1) + std::fabs(min)));
      return s;
    }
    Scalar u = (value - min) / (max - min) * Scalar(n - 1);
    if (!(u >= Scalar(0))) u = Scalar(0), s.clamped = true;
    if (u > Scalar(n - 1)) u = Scalar(n - 1), s.clamped = true;
    int i0 = static_cast<int>(std::floor(u));
    if (i0 > n - 2) i0 = n - 2;
    const Scalar f = u - Scalar(i0);
    if (!kCubic || n == 2) {
      s.count = 2;
      s.index[0] = i0;
      s.index[1] = i0 + 1;
      s.weight[0] = Scalar(1) - f;
      s.weight[1] = f;
      return s;
    }
    Scalar w[4];
    CatmullRom(f, w);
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

  static int CellOf(Scalar value, Scalar min, Scalar max, int n) noexcept {
    if (n <= 1) return 0;
    const Scalar u = (value - min) / (max - min) * Scalar(n - 1);
    if (!(u > Scalar(0))) return 0;
    if (u >= Scalar(n - 2)) return n - 2;  // compare before converting: u may exceed any int
    return static_cast<int>(std::floor(u));
  }

  static int CellIndex(Scalar phi_rad, Scalar speed_mps, Scalar steer_rad) noexcept {
    const Scalar two_pi = Scalar(2) * Scalar(3.14159265358979323846);
    Scalar u = phi_rad / two_pi;
    u = (u - std::floor(u)) * Scalar(kPhiPoints);
    int c_phi = static_cast<int>(std::floor(u));
    if (c_phi >= kPhiPoints || c_phi < 0) c_phi = 0;
    const int cells_steer = kSteerPoints == 1 ? 1 : kSteerPoints - 1;
    return (CellOf(speed_mps, kSpeedMin, kSpeedMax, kSpeedPoints) * cells_steer +
            CellOf(steer_rad, kSteerMin, kSteerMax, kSteerPoints)) * kPhiPoints + c_phi;
  }
)CPP";

}  // namespace

std::string GenerateTableHeader(const Table& table, const CodegenOptions& options) {
  CheckIdentifier(options.name);
  if (table.shard) throw InputError("codegen: the table is one shard; merge the shards first");
  for (const TablePoint& p : table.points) {
    if (p.status != LmiStatus::kFeasible) {
      throw InputError("codegen: table point " + std::to_string(p.index) + " is " + ToString(p.status) +
                       "; only fully feasible tables are emitted");
    }
  }
  if (!table.certification || !table.certification->certified ||
      table.certification->interpolation != options.interpolation) {
    throw InputError("codegen: the table is not certified for " + ToString(options.interpolation) +
                     " interpolation (run almmpc grid, or certify with --interp " + ToString(options.interpolation) + ")");
  }
  const GeneratedScalar sc = options.scalar;
  const std::string scalar = sc == GeneratedScalar::kDouble ? "double" : "float";
  const std::vector<double> values = table.InterpolationValues();
  std::ostringstream o;
  o << "// DO NOT EDIT. Generated by " << kGeneratorVersion << " (almmpc codegen) from a table file with\n"
    << "// FNV-1a 64 hash " << options.table_hash << ", solved for scenario \"" << table.scenario_name
    << "\" (LMI parameter hash " << table.scenario_hash << ").\n"
    << "// Interpolation: " << ToString(options.interpolation) << ". Scalar: " << scalar
    << ". Certified worst max_eig: " << Number(table.certification->worst_max_eig, GeneratedScalar::kDouble)
    << " (" << table.certification->subdivisions << " sub-points per cell axis).\n"
    << "// Regenerate: almmpc codegen --table T.json --name " << options.name << " --interp "
    << ToString(options.interpolation) << " --scalar " << scalar << " --out-dir DIR\n"
    << "// Dependency-free: only <array>, <cmath>, <cstdint>; no heap, no exceptions, no I/O.\n"
    << "#pragma once\n\n#include <array>\n#include <cmath>\n#include <cstdint>\n\n"
    << "struct " << options.name << " {\n"
    << "  using Scalar = " << scalar << ";\n"
    << "  using Index = std::array<int, 1>::size_type;\n"
    << "  /// FNV-1a 64 of the LMI parameters the table was solved for (almmpc.table/1 scenario.hash).\n"
    << "  static constexpr const char* kScenarioHash = \"" << table.scenario_hash << "\";\n"
    << "  static constexpr int kPhiPoints = " << table.phi_points << ";\n"
    << "  static constexpr int kSpeedPoints = " << table.speed.points << ";\n"
    << "  static constexpr int kSteerPoints = " << table.steer.points << ";\n"
    << "  static constexpr Scalar kSpeedMin = " << Number(table.speed.min, sc) << ";\n"
    << "  static constexpr Scalar kSpeedMax = " << Number(table.speed.max, sc) << ";\n"
    << "  static constexpr Scalar kSteerMin = " << Number(table.steer.min, sc) << ";\n"
    << "  static constexpr Scalar kSteerMax = " << Number(table.steer.max, sc) << ";\n"
    << "  static constexpr Scalar kErrorBound = " << Number(table.lmi.error_bound, sc) << ";  // Δ_u\n"
    << "  static constexpr Scalar kRange = " << Number(table.lmi.range, sc) << ";  // M_u\n"
    << "  static constexpr bool kCubic = " << (options.interpolation == Interpolation::kCubic ? "true" : "false")
    << ";\n"
    << "  static constexpr int kNumPoints = " << table.NumPoints() << ";\n"
    << "  /// Per grid point (φ fastest, then δ, then v): W̄ upper triangle (00 01 02 11 12 22),\n"
    << "  /// S̄ row-major, ν′, m — the decision variables of LMI (19).\n"
    << "  static constexpr std::array<Scalar, " << values.size() << "> kValues = {{\n";
  for (std::size_t i = 0; i < values.size(); i += 7) {
    o << "     ";
    for (std::size_t j = i; j < std::min(values.size(), i + 7); ++j) o << " " << Number(values[j], sc) << ",";
    o << "\n";
  }
  o << "  }};\n"
    << "  static constexpr std::array<std::uint8_t, " << table.NumPoints() << "> kFeasible = {{";
  for (int i = 0; i < table.NumPoints(); ++i) o << (i % 40 == 0 ? "\n     " : "") << " 1,";
  o << "\n  }};\n";
  const auto& cells = table.certification->cell_max_eig;
  o << "  /// Certified worst λ_max of LMI (19) over each cell's sub-points.\n"
    << "  static constexpr std::array<Scalar, " << cells.size() << "> kCellMaxEig = {{\n";
  for (std::size_t i = 0; i < cells.size(); i += 7) {
    o << "     ";
    for (std::size_t j = i; j < std::min(cells.size(), i + 7); ++j) o << " " << Number(cells[j], sc) << ",";
    o << "\n";
  }
  o << "  }};\n" << kLookupBody << "};\n";
  return o.str();
}

}  // namespace almmpc
