// The figures' scripts: every panel's axes hold the data it draws, at car scale (300 m, 8–12 m/s)
// and at the paper's (0.8 m, 0.4 m/s); the trajectory panel takes the layout that draws the route
// largest; a failed run's figures mark where it stopped and say why.
#include "sim/plot.h"

#include <algorithm>
#include <cmath>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "online/constants.h"

namespace almmpc {
namespace {

using internal::AxisRange;

// A synthetic run around an ellipse of semi-axes a, b (m) at v ± dv (m/s): the vehicle offset by
// `offset` m from the reference, steering and errors that vary, so that no panel is constant.
SimulationResult EllipseRun(double a, double b, double v, double dv, double offset, int steps, double t_sample) {
  SimulationResult result;
  for (int k = 0; k < steps; ++k) {
    const double t = k * t_sample, theta = 2 * kPi * k / steps;
    TraceRow r;
    r.t_s = t;
    r.reference = {a + a * std::cos(theta), b * std::sin(theta), theta + kPi / 2};
    r.vehicle = {r.reference[0] + offset * std::cos(theta), r.reference[1] + offset * std::sin(theta), r.reference[2]};
    r.error = {offset * std::cos(theta), offset * std::sin(theta), 0.1 * std::sin(3 * theta)};
    r.reference_speed_mps = v;
    r.speed_mps = v + dv * std::sin(theta);
    r.reference_steer_rad = 0.2 + 0.1 * std::cos(theta);
    r.steer_rad = r.reference_steer_rad + 0.05 * std::sin(5 * theta);
    r.steer_rate_radps = 0.3 * std::cos(5 * theta);
    r.cost = 1 + 100 * std::exp(-theta);
    r.lateral_error_m = offset * std::sin(2 * theta);
    r.track_progress_m = v * t;
    result.trace.push_back(r);
  }
  result.summary = {{"end", "completed"},
                    {"aborted", nullptr},
                    {"track", {{"length_m", v * steps * t_sample}}},
                    {"limits", {{"steer_rad", 0.6}, {"steer_rate_radps", 0.7}}}};
  return result;
}

SimulationResult CarRun() { return EllipseRun(150, 50, 10, 2, 0.5, 800, 0.05); }        // a 300 m × 100 m route
SimulationResult PaperRun() { return EllipseRun(0.8, 0.8, 0.4, 0.05, 0.1, 150, 0.1); }  // Example 1's circle

// The ranges a script sets, in order: ("x", range), ("y", range), ("y2", range), ...
std::vector<std::pair<std::string, AxisRange>> ScriptRanges(const std::string& script) {
  std::vector<std::pair<std::string, AxisRange>> ranges;
  const std::regex set_range(R"(set (x|y|y2)range \[([^:\]]+):([^\]]+)\])");
  for (auto it = std::sregex_iterator(script.begin(), script.end(), set_range); it != std::sregex_iterator(); ++it) {
    ranges.push_back({(*it)[1], {std::stod((*it)[2]), std::stod((*it)[3])}});
  }
  return ranges;
}

// How many of `values` lie outside `range` (0 when the axis holds the data).
int OutsideAxis(const AxisRange& range, const std::vector<double>& values) {
  int outside = 0;
  for (double v : values) outside += !range.Contains(v);
  return outside;
}

std::vector<double> PlotColumn(const SimulationResult& r, double (*field)(const TraceRow&)) {
  std::vector<double> values;
  for (const TraceRow& row : r.trace) values.push_back(field(row));
  return values;
}

// figure.png's ranges, panel by panel, against the trace's values of what each panel draws.
void CheckFigureRanges(const SimulationResult& run, double wheelbase_m) {
  const auto ranges = ScriptRanges(internal::FigureScript(run, "t", wheelbase_m));
  REQUIRE(ranges.size() == 9);  // (a) x, y; (b) t, error; (c) t, v, omega; (d) t, J
  CHECK(OutsideAxis(ranges[0].second, PlotColumn(run, [](const TraceRow& r) { return r.vehicle[0]; })) == 0);
  CHECK(OutsideAxis(ranges[0].second, PlotColumn(run, [](const TraceRow& r) { return r.reference[0]; })) == 0);
  CHECK(OutsideAxis(ranges[1].second, PlotColumn(run, [](const TraceRow& r) { return r.vehicle[1]; })) == 0);
  CHECK(OutsideAxis(ranges[1].second, PlotColumn(run, [](const TraceRow& r) { return r.reference[1]; })) == 0);
  for (int i : {2, 4, 7}) {
    CHECK(ranges[i].first == "x");
    CHECK(OutsideAxis(ranges[i].second, PlotColumn(run, [](const TraceRow& r) { return r.t_s; })) == 0);
  }
  CHECK(OutsideAxis(ranges[3].second, PlotColumn(run, [](const TraceRow& r) { return r.error[0]; })) == 0);
  CHECK(OutsideAxis(ranges[3].second, PlotColumn(run, [](const TraceRow& r) { return r.error[2]; })) == 0);
  REQUIRE(ranges[5].first == "y");
  CHECK(OutsideAxis(ranges[5].second, PlotColumn(run, [](const TraceRow& r) { return r.speed_mps; })) == 0);
  CHECK(OutsideAxis(ranges[5].second, PlotColumn(run, [](const TraceRow& r) { return r.reference_speed_mps; })) == 0);
  // The speed axis fits the speeds, not a fixed band: at most twice their spread (the margins and
  // the key's room above them), and not stretched down to zero.
  const std::vector<double> speeds = PlotColumn(run, [](const TraceRow& r) { return r.speed_mps; });
  const auto [slowest, fastest] = std::minmax_element(speeds.begin(), speeds.end());
  CHECK(ranges[5].second.Span() <= 2 * (*fastest - *slowest));
  CHECK(ranges[5].second.low > 0.5 * *slowest);
  REQUIRE(ranges[6].first == "y2");
  std::vector<double> omega;
  for (const TraceRow& r : run.trace) omega.push_back(r.speed_mps * std::tan(r.steer_rad) / wheelbase_m);
  CHECK(OutsideAxis(ranges[6].second, omega) == 0);
  CHECK(OutsideAxis(ranges[8].second, PlotColumn(run, [](const TraceRow& r) { return r.cost; })) == 0);
}

TEST_CASE("plot: FitRange holds every finite value with a margin, and never gives an empty axis", "[plot]") {
  const std::vector<double> speeds = {8.0, 9.5, 12.0, 10.1};
  const AxisRange r = internal::FitRange(speeds);
  CHECK(OutsideAxis(r, speeds) == 0);
  CHECK(r.low < 8.0);
  CHECK(r.high > 12.0);
  CHECK(r.low > 3.0);  // fits the data: a car's speeds are not drawn from zero
  CHECK(r.Span() == Approx(4.0 * 1.1));
  const AxisRange constant = internal::FitRange({10.0, 10.0});
  CHECK(constant.low < 10.0);
  CHECK(constant.high > 10.0);
  const AxisRange zero = internal::FitRange({0.0});
  CHECK(zero.Span() > 0);
  const AxisRange with_nan = internal::FitRange({std::nan(""), 1.0, INFINITY, 2.0});
  CHECK(std::isfinite(with_nan.low));
  CHECK(std::isfinite(with_nan.high));
  CHECK(with_nan.Contains(1.0));
  CHECK(with_nan.Contains(2.0));
  const AxisRange none = internal::FitRange({});
  CHECK(none.Span() > 0);
}

TEST_CASE("plot: FitSignal leaves off a lone spike and says so, keeps a transient, and flattens noise", "[plot]") {
  // Example 1's yaw rates: the first step steers at -1.56 rad (-122 rad/s), then a short transient.
  std::vector<double> omega(300, 0.5);
  omega[0] = -122.5;
  omega[1] = -2.3;
  omega[2] = -0.6;
  omega[11] = 9.3;
  omega[12] = 2.0;
  omega[13] = 1.5;
  int off = -1;
  const AxisRange r = internal::FitSignal(omega, &off);
  CHECK(off == 1);
  CHECK_FALSE(r.Contains(-122.5));
  for (double kept : {-2.3, -0.6, 0.5, 1.5, 2.0, 9.3}) CHECK(r.Contains(kept));
  // A car's speeds have no spike: every value stays.
  const std::vector<double> speeds = PlotColumn(CarRun(), [](const TraceRow& row) { return row.speed_mps; });
  CHECK(OutsideAxis(internal::FitSignal(speeds, &off), speeds) == 0);
  CHECK(off == 0);
  // Too few values to call one a spike.
  std::vector<double> few(internal::kMinSignalValues - 1, 0.5);
  few[0] = -122.5;
  CHECK(internal::FitSignal(few, &off).Contains(-122.5));
  CHECK(off == 0);
  // A constant speed with rounding noise is drawn as constant: the axis is 10 % of its size.
  std::vector<double> steady(200, 16.667);
  for (std::size_t k = 0; k < steady.size(); ++k) steady[k] += 1e-4 * std::sin(0.1 * k);
  const AxisRange s = internal::FitSignal(steady, &off);
  CHECK(s.Span() >= 0.1 * 16.667);
  CHECK(OutsideAxis(s, steady) == 0);
  // The panel says what its axis leaves off.
  SimulationResult spiked = PaperRun();
  spiked.trace[0].steer_rad = -1.558;
  CHECK_THAT(internal::FigureScript(spiked, "t", 0.2),
             Catch::Contains("set title '(c) velocities (1 value beyond the axis; trace.csv has them)'"));
}

TEST_CASE("plot: MatchAspect widens one axis to the panel's aspect and keeps every point", "[plot]") {
  for (double aspect : {0.7, 1.0, 2.4}) {
    AxisRange x{-1, 301}, y{-52, 52};
    internal::MatchAspect(aspect, &x, &y);
    CHECK(x.Span() / y.Span() == Approx(aspect));
    CHECK(x.low <= -1);
    CHECK(x.high >= 301);
    CHECK(y.low <= -52);
    CHECK(y.high >= 52);
    CHECK((x.Span() == Approx(302) || y.Span() == Approx(104)));  // only one axis grows
  }
}

TEST_CASE("plot: a long route takes the top of the page, a round one the left, both larger than a quarter", "[plot]") {
  const internal::PageLayout wide = internal::ChooseLayout({0, 300}, {-50, 50});
  CHECK(wide.trajectory_on_top);
  CHECK(wide.trajectory.width == 1.0);
  const internal::PageLayout round = internal::ChooseLayout({-0.8, 0.8}, {-0.8, 0.8});
  CHECK_FALSE(round.trajectory_on_top);
  for (const internal::PageLayout& l : {wide, round}) {
    CHECK(l.trajectory.width * l.trajectory.height > 0.4);  // the old 2 × 2 grid gave 0.25
    for (const internal::PanelBox& p : l.panels) CHECK(p.width * p.height > 0.1);
  }
}

TEST_CASE("plot: figure.png's axes hold the data of every panel at car and paper scale", "[plot]") {
  SECTION("car: 300 m route, 8-12 m/s, 2.7 m wheelbase") { CheckFigureRanges(CarRun(), 2.7); }
  SECTION("paper: Example 1's circle, 0.4 m/s, 0.2 m wheelbase") { CheckFigureRanges(PaperRun(), 0.2); }
}

TEST_CASE("plot: tracking.png's axes hold the trajectory, the gates, the steering and its limits", "[plot]") {
  SimulationResult run = CarRun();
  run.summary["gates"] = {{{"x_start_m", 320.0}, {"x_end_m", 330.0}, {"y_center_m", 70.0}, {"width_m", 4.0}}};
  const auto ranges = ScriptRanges(internal::TrackingScript(run, "t"));
  REQUIRE(ranges.size() == 8);  // (a) x, y; (b) distance, lateral; (c) t, delta; (d) t, rate
  CHECK(ranges[0].second.Contains(330.0));
  CHECK(ranges[1].second.Contains(72.0));
  CHECK(OutsideAxis(ranges[1].second, PlotColumn(run, [](const TraceRow& r) { return r.vehicle[1]; })) == 0);
  CHECK(OutsideAxis(ranges[2].second, PlotColumn(run, [](const TraceRow& r) { return r.track_progress_m; })) == 0);
  CHECK(OutsideAxis(ranges[3].second, PlotColumn(run, [](const TraceRow& r) { return r.lateral_error_m; })) == 0);
  CHECK(OutsideAxis(ranges[5].second, PlotColumn(run, [](const TraceRow& r) { return r.steer_rad; })) == 0);
  CHECK(ranges[5].second.Contains(0.6));
  CHECK(ranges[5].second.Contains(-0.6));
  CHECK(ranges[7].second.Contains(0.7));
  CHECK(ranges[7].second.Contains(-0.7));
}

TEST_CASE("plot: an aborted run's figures mark where it stopped and say why", "[plot]") {
  SimulationResult run = CarRun();
  run.trace.resize(251);  // the last row at t = 12.5 s
  run.summary["end"] = "aborted";
  run.summary["aborted"] = {{"reason", "lateral error above simulation.stop_lateral_error_m"}, {"t_s", 12.5}};
  const TraceRow& last = run.trace.back();
  const auto stop = internal::StopOf(run);
  REQUIRE(stop);
  CHECK(stop->x_m == last.vehicle[0]);
  CHECK(stop->y_m == last.vehicle[1]);
  for (const std::string& script : {internal::FigureScript(run, "t", 2.7), internal::TrackingScript(run, "t")}) {
    CHECK_THAT(script, Catch::Contains("run aborted at t = 12.50 s"));
    CHECK_THAT(script, Catch::Contains("lateral error above simulation.stop_lateral_error_m"));
    CHECK_THAT(script, Catch::Contains("set label 1 'stopped' at"));
    CHECK_THAT(script, Catch::Contains("set arrow 1 from first 12.5,"));  // the stop on the time panels
  }
  // The marker is at the vehicle's last position, inside the trajectory panel's axes.
  const std::string figure = internal::FigureScript(run, "t", 2.7);
  std::ostringstream at;
  at.precision(17);
  at << "set label 1 'stopped' at " << last.vehicle[0] << ',' << last.vehicle[1] << ' ';
  CHECK_THAT(figure, Catch::Contains(at.str()));
  const auto ranges = ScriptRanges(figure);
  CHECK(ranges[0].second.Contains(last.vehicle[0]));
  CHECK(ranges[1].second.Contains(last.vehicle[1]));
  // The stop's line stands inside the time axes, clear of the right-hand frame.
  for (int i : {2, 4, 7}) CHECK(ranges[i].second.high > 12.5);
}

TEST_CASE("plot: a run behind the track says how far it got and a completed run has no stop marker", "[plot]") {
  SimulationResult behind = CarRun();
  behind.trace.resize(400);
  behind.summary["end"] = "behind";
  behind.summary["track"]["length_m"] = 400.0;
  CHECK_THAT(internal::FigureScript(behind, "t", 2.7), Catch::Contains("run ended behind at t = 19.95 s"));
  CHECK_THAT(internal::FigureScript(behind, "t", 2.7), Catch::Contains("of 400.00 m of the track driven"));
  for (const char* end : {"completed", "duration"}) {
    SimulationResult run = CarRun();
    run.summary["end"] = end;
    CHECK_FALSE(internal::StopOf(run));
    CHECK_THAT(internal::FigureScript(run, "t", 2.7), !Catch::Contains("stopped"));
    CHECK_THAT(internal::TrackingScript(run, "t"), !Catch::Contains("set arrow"));
  }
}

TEST_CASE("plot: a title with a quote stays one gnuplot string", "[plot]") {
  const std::string script = internal::FigureScript(PaperRun(), "driver's loop", 0.2);
  CHECK_THAT(script, Catch::Contains("set multiplot title 'driver''s loop'"));
}

}  // namespace
}  // namespace almmpc
