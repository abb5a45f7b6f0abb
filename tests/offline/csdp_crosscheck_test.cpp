// Cross-check of the Ipopt barrier backend (SolveLmi) against an independent SDP solver
// (CSDP, offline/csdp/csdp_backend.h) on LMI (19): max-margin and min-alpha optimal values.
#include <algorithm>
#include <cmath>
#include <iomanip>
#include <iostream>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "offline/csdp/csdp_backend.h"
#include "offline/lmi/barrier_solver.h"
#include "offline/lmi/lmi_problem.h"
#include "offline/lmi/lmi_solver.h"
#include "offline/scenario/scenario.h"
#include "offline/tables/scenario_lmi.h"

namespace almmpc {
namespace {

// What each solver guarantees for the max-margin optimum t*: CSDP a relative error of
// ~1e-10 (objtol on a rescaled objective); the Ipopt path the target LmiOptions::relative_gap
// (1e-8), or kLmiAcceptableRelativeGap (1e-6) where Ipopt stops centring first. Their sum is
// ≤ 1.0001e-6; the tolerance is twice it, because the path's gap 2·degree·μ bounds t − t* only
// near the central path.
constexpr double kMaxMarginRelTol = 2 * kLmiAcceptableRelativeGap;
// Min-alpha: the Ipopt path runs to relative_gap (identity) or to the Dinkelbach inner gap 1e-7
// (scalar), CSDP bisects to 1e-9: the sum ≤ 1.1e-7, and 1e-6 leaves a factor of 9 for the
// conditioning of the optimum.
constexpr double kMinAlphaRelTol = 1e-6;
// CSDP certificate: t = y_t should equal λ_max(M(x)) up to CSDP's relative dual infeasibility
// (atytol 1e-10) times ‖C‖ (~30 here): 1e-8 absolute is generous and still ≪ |t| ≈ 1e-4.
constexpr double kCertificateTol = 1e-8;
// Certification margin of the min-alpha problems (the scenarios' lmi.margin).
constexpr double kMargin = 1e-9;

std::string ConfigPath(const std::string& name) { return std::string(ALMMPC_SOURCE_DIR) + "/configs/" + name; }

struct Case {
  std::string name;
  LmiParameters params;
  OperatingPoint<double> op;
};

double RelDiff(double a, double b) { return std::abs(a - b) / std::max(std::abs(a), std::abs(b)); }

std::vector<Case> Cases() {
  std::vector<Case> cases;
  const Scenario s1 = LoadScenario(ConfigPath("example1-circle.json"));
  const Scenario s2 = LoadScenario(ConfigPath("example2-figure-eight.json"));
  for (const Multiplier mult : {Multiplier::kIdentity, Multiplier::kScalar}) {
    LmiParameters p = LmiParametersFromScenario(s1);
    p.multiplier = mult;
    const std::vector<double> phis = mult == Multiplier::kIdentity ? std::vector<double>{0.0, 0.7, 1.9, 3.1, 4.4, 5.8}
                                                                   : std::vector<double>{0.0, 2.6};
    for (const double phi : phis)
      cases.push_back({"ex1 " + ToString(mult) + " phi=" + std::to_string(phi), p, s1.DefaultOperatingPoint(phi)});
  }
  // Example 2: operating points inside its grid (v ∈ [0.06, 0.23], δ ∈ [−1.05, 1.05]).
  const std::vector<OperatingPoint<double>> ops{{0.3, 0.20, 0.10}, {1.2, 0.10, 0.60},  {2.5, 0.15, -0.90},
                                                {4.0, 0.07, 1.00}, {5.5, 0.22, -0.30}, {3.3, 0.12, -1.04}};
  for (const Multiplier mult : {Multiplier::kScalar, Multiplier::kIdentity}) {
    LmiParameters p = LmiParametersFromScenario(s2);
    p.multiplier = mult;
    for (const auto& op : ops)
      cases.push_back({"ex2 " + ToString(mult) + " phi=" + std::to_string(op.heading_rad) +
                           " v=" + std::to_string(op.speed_mps) + " delta=" + std::to_string(op.steer_rad),
                       p, op});
  }
  return cases;
}

}  // namespace

TEST_CASE("CSDP and Ipopt agree on the max-margin and min-alpha optima of LMI (19)", "[csdp]") {
  BarrierSolver solver;
  int max_margin_checked = 0, min_alpha_checked = 0, scalar_min_alpha_checked = 0, infeasible_checked = 0;
  double worst_max_margin = 0, worst_min_alpha = 0;
  std::cout << std::setprecision(10);
  for (const Case& c : Cases()) {
    INFO(c.name);
    const LmiProblem problem = AssembleLmi(c.params, c.op);

    LmiOptions mm;
    mm.objective = LmiObjective::kMaxMargin;
    mm.margin = kMargin;
    const LmiSolution ipopt = SolveLmi(problem, mm, solver);
    const CsdpResult csdp = SolveMaxMarginCsdp(problem);
    std::cout << c.name << "\n  max-margin: ipopt t=" << ipopt.objective_value << " [" << ToString(ipopt.status)
              << (ipopt.detail.empty() ? "" : ": " + ipopt.detail) << "; stages=" << ipopt.stages
              << " newton_decrement=" << ipopt.newton_decrement << "]  csdp t=" << csdp.value << " (y_t=" << csdp.t
              << ", pobj=" << csdp.primal_objective << ", ret=" << csdp.return_code << ", " << csdp.solve_time_s * 1e3
              << " ms)  rel.diff=" << RelDiff(ipopt.objective_value, csdp.value) << "\n";
    REQUIRE(csdp.ok);
    // CSDP's own certificate: its t bounds λ_max(M(x)) at its x.
    CHECK(csdp.max_eig - csdp.t <= kCertificateTol);
    if (csdp.value > 0 && ipopt.status == LmiStatus::kInfeasible) {
      // SolveLmi's max-margin path stops as soon as infeasibility is proved (t − gap >
      // −margin): its value is then an upper bound of the optimum, not the optimum. Check
      // only that it is one, and that CSDP's primal bound confirms infeasibility.
      CHECK(ipopt.objective_value >= csdp.value * (1 - kMaxMarginRelTol));
      CHECK(csdp.primal_objective > 0);
      ++infeasible_checked;
      continue;
    }
    CHECK(RelDiff(ipopt.objective_value, csdp.value) <= kMaxMarginRelTol);
    worst_max_margin = std::max(worst_max_margin, RelDiff(ipopt.objective_value, csdp.value));
    ++max_margin_checked;

    if (csdp.value >= -kMargin) continue;  // infeasible point: no min-alpha problem
    LmiOptions ma = mm;
    ma.objective = LmiObjective::kMinAlpha;
    const LmiSolution ipopt_a = SolveLmi(problem, ma, solver);
    const CsdpResult csdp_a = SolveMinAlphaCsdp(problem, kMargin);
    std::cout << "  min-alpha: ipopt alpha=" << ipopt_a.alpha_u << " m=" << ipopt_a.variables.m << " ("
              << ToString(ipopt_a.status) << ", " << ipopt_a.detail << ")  csdp alpha=" << csdp_a.value << " in ["
              << csdp_a.lower_bound << ", " << csdp_a.value << "] m=" << (csdp_a.x.size() > 13 ? csdp_a.x[13] : 1.0)
              << " max_eig=" << csdp_a.max_eig << " ret=" << csdp_a.return_code << " solves=" << csdp_a.sdp_solves
              << (csdp_a.detail.empty() ? "" : " (" + csdp_a.detail + ")")
              << "  rel.diff=" << RelDiff(ipopt_a.alpha_u, csdp_a.value) << "\n";
    REQUIRE(csdp_a.ok);
    CHECK(csdp_a.max_eig <= -kMargin);
    CHECK(RelDiff(ipopt_a.alpha_u, csdp_a.value) <= kMinAlphaRelTol);
    worst_min_alpha = std::max(worst_min_alpha, RelDiff(ipopt_a.alpha_u, csdp_a.value));
    ++min_alpha_checked;
    if (c.params.multiplier == Multiplier::kScalar) ++scalar_min_alpha_checked;
  }
  std::cout << "checked: max-margin " << max_margin_checked << ", min-alpha " << min_alpha_checked << " (scalar "
            << scalar_min_alpha_checked << "), infeasible " << infeasible_checked
            << "; worst relative difference: max-margin " << worst_max_margin << " (tolerance " << kMaxMarginRelTol
            << "), min-alpha " << worst_min_alpha << " (tolerance " << kMinAlphaRelTol << ")\n";
  CHECK(max_margin_checked >= 10);
  CHECK(min_alpha_checked >= 10);
  CHECK(scalar_min_alpha_checked >= 5);
  CHECK(infeasible_checked >= 1);  // Example 2, identity, |δ_d| ≥ 1 rad (docs/design.md §4)
}

}  // namespace almmpc
