// almmpc — the figures of simulate and compare, drawn by gnuplot.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "sim/compare.h"
#include "sim/simulator.h"

namespace almmpc {

/// Writes data files and a gnuplot script into `dir` and runs gnuplot: figure.png, the four panels
/// of the paper's Figures 3/4 (trajectory, errors, velocities, cost), and tracking.png (trajectory
/// with gates, lateral error, steering and its rate). Returns the PNG paths.
/// Throws std::runtime_error if gnuplot fails.
std::vector<std::string> PlotSimulation(const SimulationResult& result, const std::string& dir,
                                        const std::string& title, double wheelbase_m);
/// Comparison figures: W and u differences over time, step-time distributions.
std::vector<std::string> PlotComparison(const Comparison& comparison, const std::string& dir, const std::string& title);

namespace internal {

/// An axis range [low, high].
struct AxisRange {
  double low = 0;
  double high = 0;
  double Span() const { return high - low; }
  bool Contains(double v) const { return low <= v && v <= high; }
};

/// The range of the finite `values`, widened on each side by `margin` × its span. Constant data
/// gets ±5 % of its value (±1 at zero, and for no data) so that gnuplot never gets an empty axis.
AxisRange FitRange(const std::vector<double>& values, double margin = 0.05);

/// The axis of a signal against time: FitRange of `values` less their isolated spikes, and never
/// narrower than kMinRelativeSpan of the values' size.
/// - A spike is an extreme value whose gap to the rest exceeds kSpikeFence times the rest's span;
///   at most 1 % of the values go (none of fewer than kMinSignalValues). One spike (the paper's
///   first step steers at -1.56 rad, a yaw rate of -122 rad/s) would otherwise flatten the rest of
///   its panel; `left_off` counts the values beyond the axis, for the panel's title.
/// - The least span keeps a speed of 16.667 m/s that wanders by 1e-4 a constant speed on the page,
///   not its rounding noise stretched over the panel.
inline constexpr double kSpikeFence = 5;
inline constexpr std::size_t kMinSignalValues = 100;
inline constexpr double kMinRelativeSpan = 0.1;
AxisRange FitSignal(const std::vector<double>& values, int* left_off, double margin = 0.05);

/// Widens x or y about its centre so that x.Span() / y.Span() == aspect: an equal-aspect panel
/// whose plot area has that width-to-height ratio then fills it instead of shrinking to a strip.
void MatchAspect(double aspect, AxisRange* x, AxisRange* y);

/// A panel's place on the page, in fractions of the page (gnuplot's `set origin` and `set size`).
struct PanelBox {
  double x = 0, y = 0, width = 0, height = 0;
};

/// One large trajectory panel and three smaller ones: the trajectory across the top (a long,
/// flat route) or down the left (a round or tall one), whichever draws the route larger.
struct PageLayout {
  PanelBox trajectory;
  std::array<PanelBox, 3> panels;
  bool trajectory_on_top = false;
  double trajectory_aspect = 1;  ///< width / height of the trajectory panel's plot area
};
PageLayout ChooseLayout(const AxisRange& x, const AxisRange& y);

/// Where and why a failed run stopped (summary `end` "aborted" or "behind"); none otherwise.
struct RunStop {
  double t_s = 0;
  double x_m = 0, y_m = 0;  ///< the vehicle's last recorded position
  double progress_m = 0;    ///< distance driven along the track by then
  std::string caption;      ///< the page's caption: what happened, when, and why
};
std::optional<RunStop> StopOf(const SimulationResult& result);

/// The gnuplot scripts of figure.png and tracking.png (PlotSimulation runs them on trace.csv).
std::string FigureScript(const SimulationResult& result, const std::string& title, double wheelbase_m);
std::string TrackingScript(const SimulationResult& result, const std::string& title);

}  // namespace internal
}  // namespace almmpc
