// almmpc — the figures of simulate and compare, drawn by gnuplot.
#pragma once

#include <string>
#include <vector>

#include "sim/compare.h"
#include "sim/simulator.h"

namespace almmpc {

/// Writes data files and a gnuplot script into `dir` and runs gnuplot: the four panels of the
/// paper's Figures 3/4 (trajectory, errors, velocities, cost). Returns the PNG paths.
/// Throws std::runtime_error if gnuplot fails.
std::vector<std::string> PlotSimulation(const SimulationResult& result, const std::string& dir,
                                        const std::string& title, double wheelbase_m);
/// Comparison figures: W and u differences over time, step-time distributions.
std::vector<std::string> PlotComparison(const Comparison& comparison, const std::string& dir, const std::string& title);

}  // namespace almmpc
