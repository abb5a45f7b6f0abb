// libFuzzer target: arbitrary bytes → the scenario parser. The parse either returns a scenario
// that keeps the rules the parser promises or throws InputError with a one-line message naming
// the file; a crash, another exception or a sanitizer report is a finding.
#include <cmath>
#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

#include "fuzz_support.h"
#include "offline/lmi/lmi_problem.h"
#include "offline/scenario/json_reader.h"
#include "offline/scenario/scenario.h"
#include "offline/tables/scenario_lmi.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using almmpc::fuzz::Require;
  const std::string source = "fuzz.json";
  return almmpc::fuzz::ParseOrRefuse(data, size, source, [&](const std::string& text) {
    const almmpc::Scenario s = almmpc::ParseScenario(almmpc::ParseJsonText(text, source), source);
    const almmpc::LmiParameters p = almmpc::LmiParametersFromScenario(s);
    Require(p.vehicle.sample_time_s > 0 && p.vehicle.wheelbase_m > 0, "T or l not positive");
    Require(p.gamma_bar > 0 && p.gamma_bar < 1, "gamma_bar outside (0, 1)");
    Require(p.error_bound > 0 && p.error_bound < p.range, "not 0 < Delta_u < M_u");
    Require(std::isfinite(p.GammaTilde()) && std::isfinite(p.NuBoundPerM()), "gamma tilde or nu bound not finite");
    for (double q : p.q1) Require(q > 0 && std::isfinite(1 / q), "Q1 entry not invertible");
    for (double q : p.q2) Require(q > 0 && std::isfinite(1 / q), "Q2 entry not invertible");
    Require(s.horizon >= 1 && s.grid.phi_points >= 2, "horizon or phi grid out of range");
    if (s.grid.speed_mps)
      Require(s.grid.speed_mps->points >= 2 && s.grid.speed_mps->max > s.grid.speed_mps->min, "speed axis");
    if (s.grid.steer_rad)
      Require(std::abs(s.grid.steer_rad->max) < 1.5 && std::abs(s.grid.steer_rad->min) < 1.5, "steer axis");
    // The canonical parameters a table records (and hashes) must serialise.
    Require(!almmpc::Fnv1a64Hex(almmpc::LmiParametersJson(s).dump()).empty(), "parameter hash");
  });
}
