#include "sim/plot.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iomanip>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "offline/scenario/json_output.h"

namespace almmpc {
namespace {

// Writes `name`.gp beside the data (kept, so that a figure can be redrawn by hand) and runs it.
void RunGnuplot(const std::string& dir, const std::string& name, const std::string& script) {
  const std::string file = name + ".gp";
  {
    std::ofstream out(std::filesystem::path(dir) / file);
    out << script;
  }
  const std::string command = "cd '" + dir + "' && gnuplot " + file + " 2>gnuplot.log";
  if (std::system(command.c_str()) != 0) {
    throw std::runtime_error("gnuplot failed; see " + (std::filesystem::path(dir) / "gnuplot.log").string());
  }
}

// The page of figure.png and tracking.png, and the part of a panel that is not its plot area
// (tick labels, axis labels, title) at font 10: what the trajectory's aspect is matched to.
constexpr double kPageWidthPx = 1400, kPageHeightPx = 1000;
constexpr double kFrameWidthPx = 100, kFrameHeightPx = 90;
// A key's row, and its padding, in pixels at font 10.
constexpr double kKeyRowPx = 16, kKeyPadPx = 8;
// Page fractions kept free above the panels (the page's title) and below them (a stop's caption).
constexpr double kTitleBand = 0.04, kCaptionBand = 0.04;

using Field = std::function<double(const TraceRow&)>;

double PlotWidthPx(const internal::PanelBox& box) { return box.width * kPageWidthPx - kFrameWidthPx; }
double PlotHeightPx(const internal::PanelBox& box) { return box.height * kPageHeightPx - kFrameHeightPx; }

// Raises the top of `y` so that the key's `rows` (drawn inside, top right) sit above the data
// rather than over it.
internal::AxisRange WithKeyRoom(internal::AxisRange y, int rows, const internal::PanelBox& box) {
  const double key_share = std::min(0.5, (rows * kKeyRowPx + kKeyPadPx) / PlotHeightPx(box));
  y.high = y.low + y.Span() / (1 - key_share);
  return y;
}

// Every row's value of every field, for the range of the panel that draws them.
std::vector<double> Values(const std::vector<TraceRow>& trace, const std::vector<Field>& fields) {
  std::vector<double> values;
  values.reserve(trace.size() * fields.size());
  for (const Field& field : fields) {
    for (const TraceRow& row : trace) values.push_back(field(row));
  }
  return values;
}

// A gnuplot single-quoted string (a quote inside is written twice).
std::string Quote(const std::string& text) {
  std::string quoted = "'";
  for (char c : text) quoted += c == '\'' ? std::string("''") : std::string(1, c);
  return quoted + "'";
}

void Header(std::ostream& gp, const std::string& png, const std::string& title) {
  gp << "set datafile separator ','\nset key autotitle columnhead\nset terminal pngcairo size " << kPageWidthPx << ','
     << kPageHeightPx << " font ',10'\nset output '" << png << "'\nset multiplot title " << Quote(title) << '\n';
}

void Place(std::ostream& gp, const internal::PanelBox& box, bool equal_aspect) {
  gp << "set origin " << box.x << ',' << box.y << "\nset size " << (equal_aspect ? "ratio -1 " : "noratio ")
     << box.width << ',' << box.height << '\n';
}

void SetRange(std::ostream& gp, const char* axis, const internal::AxisRange& r) {
  gp << "set " << axis << "range [" << r.low << ':' << r.high << "]\n";
}

// Places a time (or distance) panel with the axes that fit its data, and marks the stop on it.
void BeginPanel(std::ostream& gp, const internal::PanelBox& box, const internal::AxisRange& x,
                const internal::AxisRange& y, int key_rows, const std::optional<internal::RunStop>& stop,
                double stop_at) {
  Place(gp, box, false);
  // A stopped run's axis runs a little past the stop, so that its line stands clear of the frame.
  SetRange(gp, "x", stop ? internal::AxisRange{x.low, x.high + 0.03 * x.Span()} : x);
  SetRange(gp, "y", WithKeyRoom(y, key_rows, box));
  if (stop) {
    gp << "set arrow 1 from first " << stop_at << ", graph 0 to first " << stop_at
       << ", graph 1 nohead lw 2 dt 3 lc rgb 'magenta' front\n";
  }
}

// A panel's title, saying how many values its axes leave off (internal::FitSignal).
std::string Title(const std::string& text, int left_off) {
  if (left_off == 0) return "set title " + Quote(text) + "\n";
  return "set title " +
         Quote(text + " (" + std::to_string(left_off) + (left_off == 1 ? " value" : " values") +
               " beyond the axis; trace.csv has them)") +
         "\n";
}

// The trajectory panel's frame: the axes that hold the route and the vehicle (and the gates, when
// drawn), and the layout that draws them largest. Equal aspect keeps the geometry honest, except
// with gates: a lane change is 150 m long and 5 m wide, and equal axes would hide them.
struct TrajectoryFrame {
  internal::PageLayout layout;
  internal::AxisRange x, y;
  bool equal_aspect = true;
};

TrajectoryFrame FrameTrajectory(const SimulationResult& result, bool with_gates, int key_rows) {
  std::vector<double> xs = Values(
      result.trace, {[](const TraceRow& r) { return r.reference[0]; }, [](const TraceRow& r) { return r.vehicle[0]; }});
  std::vector<double> ys = Values(
      result.trace, {[](const TraceRow& r) { return r.reference[1]; }, [](const TraceRow& r) { return r.vehicle[1]; }});
  TrajectoryFrame frame;
  frame.equal_aspect = !with_gates;
  if (with_gates) {
    for (const nlohmann::json& g : result.summary["gates"]) {
      const double yc = g["y_center_m"], w = g["width_m"];
      xs.insert(xs.end(), {g["x_start_m"].get<double>(), g["x_end_m"].get<double>()});
      ys.insert(ys.end(), {yc - w / 2, yc + w / 2});
    }
  }
  frame.x = internal::FitRange(xs);
  frame.y = internal::FitRange(ys);
  frame.layout = internal::ChooseLayout(frame.x, frame.y);
  frame.y = WithKeyRoom(frame.y, key_rows, frame.layout.trajectory);
  if (frame.equal_aspect) internal::MatchAspect(frame.layout.trajectory_aspect, &frame.x, &frame.y);
  return frame;
}

// Places the trajectory panel; a stopped run gets a point where it stopped and the page its caption
// (labels, unset after the panel so that the caption is drawn once).
void BeginTrajectory(std::ostream& gp, const TrajectoryFrame& frame, const std::optional<internal::RunStop>& stop) {
  Place(gp, frame.layout.trajectory, frame.equal_aspect);
  SetRange(gp, "x", frame.x);
  SetRange(gp, "y", frame.y);
  gp << "set xlabel 'x (m)'\nset ylabel 'y (m)'\n";
  if (!stop) return;
  gp << "set label 1 " << Quote("stopped") << " at " << stop->x_m << ',' << stop->y_m
     << " point pt 7 ps 2.5 lc rgb 'magenta' offset 1.5,1 tc rgb 'magenta' front\n"
     << "set label 2 " << Quote(stop->caption) << " at screen 0.5," << kCaptionBand / 2
     << " center noenhanced tc rgb 'red' font ',13' front\n";
}

// The limit lines ±limit of a panel (nothing when the scenario sets no limit).
std::string LimitLines(const nlohmann::json& limits, const char* key) {
  if (!limits.contains(key)) return "";
  const double d = limits[key];
  std::ostringstream out;
  out.precision(17);
  out << ", " << d << " with lines lc rgb 'blue' title 'limit', " << -d << " with lines lc rgb 'blue' notitle";
  return out.str();
}

// A trace column with the scenario's limit beside it: the values a steering panel's axis must hold.
std::vector<double> WithLimit(std::vector<double> values, const nlohmann::json& limits, const char* key) {
  if (limits.contains(key)) values.insert(values.end(), {limits[key].get<double>(), -limits[key].get<double>()});
  return values;
}

internal::AxisRange TimeRange(const std::vector<TraceRow>& trace) {
  return internal::FitRange(Values(trace, {[](const TraceRow& r) { return r.t_s; }}), 0);
}

}  // namespace

namespace internal {

AxisRange FitRange(const std::vector<double>& values, double margin) {
  double low = std::numeric_limits<double>::infinity(), high = -low;
  for (double v : values) {
    if (!std::isfinite(v)) continue;
    low = std::min(low, v);
    high = std::max(high, v);
  }
  if (low > high) return {-1, 1};
  if (low == high) {
    const double half = low == 0 ? 1.0 : 0.05 * std::abs(low);
    return {low - half, high + half};
  }
  const double pad = margin * (high - low);
  return {low - pad, high + pad};
}

namespace {

// The finite `values`, sorted, less their isolated spikes (FitSignal); `left_off` counts those.
std::vector<double> WithoutSpikes(const std::vector<double>& values, int* left_off) {
  std::vector<double> sorted;
  for (double v : values) {
    if (std::isfinite(v)) sorted.push_back(v);
  }
  std::sort(sorted.begin(), sorted.end());
  *left_off = 0;
  if (sorted.size() < kMinSignalValues) return sorted;
  // [lo, hi]: the values kept. The lowest (or highest) goes while its gap to the next exceeds
  // kSpikeFence times the span of the rest, at most 1 % of the values: a spike goes, a transient
  // that the neighbouring samples share stays.
  std::size_t lo = 0, hi = sorted.size() - 1;
  const std::size_t most = sorted.size() / 100;
  auto stands_apart = [](double gap, double rest) { return gap > kSpikeFence * rest; };
  while (lo + (sorted.size() - 1 - hi) < most && hi - lo >= 2) {
    if (stands_apart(sorted[lo + 1] - sorted[lo], sorted[hi] - sorted[lo + 1])) {
      ++lo;
    } else if (stands_apart(sorted[hi] - sorted[hi - 1], sorted[hi - 1] - sorted[lo])) {
      --hi;
    } else {
      break;
    }
  }
  *left_off = static_cast<int>(lo + (sorted.size() - 1 - hi));
  return std::vector<double>(sorted.begin() + lo, sorted.begin() + hi + 1);
}

}  // namespace

AxisRange FitSignal(const std::vector<double>& values, int* left_off, double margin) {
  const std::vector<double> kept = WithoutSpikes(values, left_off);
  const AxisRange fitted = FitRange(kept, margin);
  if (kept.empty()) return fitted;
  const double least = kMinRelativeSpan * std::max(std::abs(kept.front()), std::abs(kept.back()));
  const double centre = 0.5 * (fitted.low + fitted.high);
  return {std::min(fitted.low, centre - 0.5 * least), std::max(fitted.high, centre + 0.5 * least)};
}

void MatchAspect(double aspect, AxisRange* x, AxisRange* y) {
  const double width = std::max(x->Span(), aspect * y->Span());
  // About the centre, never inside the range given (rounding of the centre cannot drop a point).
  auto widen = [](AxisRange* r, double span) {
    const double centre = 0.5 * (r->low + r->high);
    *r = {std::min(r->low, centre - 0.5 * span), std::max(r->high, centre + 0.5 * span)};
  };
  widen(x, width);
  widen(y, width / aspect);
}

namespace {

PageLayout TopLayout() {
  const double bottom = kCaptionBand, top = 1 - kTitleBand, split = bottom + 0.45 * (top - bottom);
  PageLayout layout;
  layout.trajectory_on_top = true;
  layout.trajectory = {0, split, 1, top - split};
  for (int i = 0; i < 3; ++i) layout.panels[i] = {i / 3.0, bottom, 1 / 3.0, split - bottom};
  return layout;
}

PageLayout LeftLayout() {
  const double bottom = kCaptionBand, height = 1 - kTitleBand - kCaptionBand, split = 0.56;
  PageLayout layout;
  layout.trajectory = {0, bottom, split, height};
  for (int i = 0; i < 3; ++i) layout.panels[i] = {split, bottom + (2 - i) * height / 3, 1 - split, height / 3};
  return layout;
}

}  // namespace

PageLayout ChooseLayout(const AxisRange& x, const AxisRange& y) {
  // Pixels per metre of the route drawn at equal aspect in the layout's trajectory panel.
  auto scale = [&](const PageLayout& l) {
    return std::min(PlotWidthPx(l.trajectory) / x.Span(), PlotHeightPx(l.trajectory) / y.Span());
  };
  PageLayout top = TopLayout(), left = LeftLayout();
  PageLayout& chosen = scale(top) > scale(left) ? top : left;
  chosen.trajectory_aspect = PlotWidthPx(chosen.trajectory) / PlotHeightPx(chosen.trajectory);
  return chosen;
}

std::optional<RunStop> StopOf(const SimulationResult& result) {
  const nlohmann::json& s = result.summary;
  const std::string end = s.is_object() ? s.value("end", "") : "";
  if ((end != "aborted" && end != "behind") || result.trace.empty()) return std::nullopt;
  const TraceRow& last = result.trace.back();
  RunStop stop{last.t_s, last.vehicle[0], last.vehicle[1], last.track_progress_m, ""};
  std::ostringstream caption;
  caption << std::fixed << std::setprecision(2);
  if (end == "aborted") {
    const nlohmann::json aborted = s.contains("aborted") ? s["aborted"] : nlohmann::json(nullptr);
    if (aborted.is_object()) stop.t_s = aborted.value("t_s", stop.t_s);
    caption << "run aborted at t = " << stop.t_s << " s, " << stop.progress_m << " m along the track: "
            << (aborted.is_object() ? aborted.value("reason", "no reason recorded") : "no reason recorded");
  } else {
    caption << "run ended behind at t = " << stop.t_s << " s: " << stop.progress_m << " of "
            << (s.contains("track") ? s["track"].value("length_m", 0.0) : 0.0)
            << " m of the track driven (it did not reach the end or a lap within its duration)";
  }
  stop.caption = caption.str();
  return stop;
}

std::string FigureScript(const SimulationResult& result, const std::string& title, double wheelbase_m) {
  const std::vector<TraceRow>& trace = result.trace;
  const TrajectoryFrame frame = FrameTrajectory(result, false, 3);
  const std::optional<RunStop> stop = StopOf(result);
  const AxisRange t = TimeRange(trace);
  const double stop_t = stop ? stop->t_s : 0;
  std::ostringstream gp;
  gp.precision(17);
  Header(gp, "figure.png", title);
  BeginTrajectory(gp, frame, stop);
  gp << "set title '(a) trajectory'\n"
     << "plot 'trace.csv' using 2:3 with lines lw 2 lc rgb 'black' title 'reference', "
        "'' using 5:6 with lines dt 2 lw 2 lc rgb 'red' title 'vehicle', "
        "'' every ::0::0 using 5:6 with points pt 6 ps 3 lc rgb 'blue' title 'start'\n"
     << "unset label\n";
  int off = 0;
  BeginPanel(gp, frame.layout.panels[0], t,
             FitSignal(Values(trace, {[](const TraceRow& r) { return r.error[0]; },
                                      [](const TraceRow& r) { return r.error[1]; },
                                      [](const TraceRow& r) { return r.error[2]; }}),
                       &off),
             3, stop, stop_t);
  gp << Title("(b) tracking error", off) << "set xlabel 't (s)'\nset ylabel 'error'\n"
     << "plot 'trace.csv' using 1:8 with lines lw 2 lc rgb 'red' title 'x error (m)', "
        "'' using 1:9 with lines lw 2 lc rgb 'black' title 'y error (m)', "
        "'' using 1:10 with lines lw 2 lc rgb 'blue' title 'heading error (rad)'\n";
  // Speeds on the left axis, yaw rates on the right: a car's 10 m/s would flatten its 0.5 rad/s.
  const double l = wheelbase_m;
  BeginPanel(gp, frame.layout.panels[1], t,
             FitSignal(Values(trace, {[](const TraceRow& r) { return r.speed_mps; },
                                      [](const TraceRow& r) { return r.reference_speed_mps; }}),
                       &off),
             4, stop, stop_t);
  int omega_off = 0;
  SetRange(
      gp, "y2",
      WithKeyRoom(FitSignal(Values(trace, {[l](const TraceRow& r) { return r.speed_mps * std::tan(r.steer_rad) / l; },
                                           [l](const TraceRow& r) {
                                             return r.reference_speed_mps * std::tan(r.reference_steer_rad) / l;
                                           }}),
                            &omega_off),
                  4, frame.layout.panels[1]));
  gp << Title("(c) velocities", off + omega_off)
     << "set ylabel 'v (m/s)'\nset y2label 'omega (rad/s)'\nset ytics nomirror\n"
     << "set y2tics\nl = " << wheelbase_m << "  # omega = v tan(delta) / l\n"
     << "plot 'trace.csv' using 1:15 with lines lw 2 lc rgb 'red' title 'v_e', "
        "'' using 1:13 with lines dt 2 lw 2 lc rgb 'black' title 'v_d', "
        "'' using 1:($15*tan($16)/l) axes x1y2 with lines lw 2 lc rgb 'blue' title 'omega_e', "
        "'' using 1:($13*tan($14)/l) axes x1y2 with lines dt 2 lw 2 lc rgb 'dark-green' title 'omega_d'\n"
     << "unset y2tics\nunset y2label\nset ytics mirror\n";
  BeginPanel(gp, frame.layout.panels[2], t, FitSignal(Values(trace, {[](const TraceRow& r) { return r.cost; }}), &off),
             1, stop, stop_t);
  gp << Title("(d) cost J of (18)", off) << "set ylabel 'J'\n"
     << "plot 'trace.csv' using 1:21 with lines lw 2 lc rgb 'black' title 'J'\n"
     << "unset multiplot\n";
  return gp.str();
}

// tracking.png: the trajectory with the cone gates of a lane change, the lateral error to the track
// against the distance driven, and the applied steering and its rate against their limits.
std::string TrackingScript(const SimulationResult& result, const std::string& title) {
  const std::vector<TraceRow>& trace = result.trace;
  const nlohmann::json& summary = result.summary;
  const bool gates = summary.contains("gates");
  const TrajectoryFrame frame = FrameTrajectory(result, gates, 2);
  const std::optional<RunStop> stop = StopOf(result);
  std::ostringstream gp;
  gp.precision(17);
  Header(gp, "tracking.png", title);
  int object = 1;
  if (gates) {
    // Each gate as its two cone lines.
    for (const nlohmann::json& g : summary["gates"]) {
      const double x0 = g["x_start_m"], x1 = g["x_end_m"], yc = g["y_center_m"], w = g["width_m"];
      gp << "set object " << object++ << " rect from " << x0 << ',' << yc - w / 2 << " to " << x1 << ',' << yc + w / 2
         << " fs empty border rgb 'orange' lw 2\n";
    }
  }
  BeginTrajectory(gp, frame, stop);
  gp << "set title '(a) trajectory" << (gates ? " and gates" : "") << "'\n"
     << "plot 'trace.csv' using 2:3 with lines lw 2 lc rgb 'black' title 'reference', "
        "'' using 5:6 with lines dt 2 lw 2 lc rgb 'red' title 'vehicle (rear axle)'\n"
     << "unset object\nunset label\n";
  int off = 0;
  BeginPanel(gp, frame.layout.panels[0],
             FitRange(Values(trace, {[](const TraceRow& r) { return r.track_progress_m; }}), 0),
             FitSignal(Values(trace, {[](const TraceRow& r) { return r.lateral_error_m; }}), &off), 1, stop,
             stop ? stop->progress_m : 0);
  gp << Title("(b) lateral error to the track", off)
     << "set xlabel 'distance along the track (m)'\nset ylabel 'lateral error (m), > 0 left'\n"
     << "plot 'trace.csv' using 31:26 with lines lw 2 lc rgb 'red' title 'lateral error'\n";
  const nlohmann::json limits = summary.value("limits", nlohmann::json::object());
  const AxisRange t = TimeRange(trace);
  const double stop_t = stop ? stop->t_s : 0;
  // The steering panels hold every value and the limits: a spike against a limit is what they show.
  BeginPanel(gp, frame.layout.panels[1], t,
             FitRange(WithLimit(Values(trace, {[](const TraceRow& r) { return r.steer_rad; },
                                               [](const TraceRow& r) { return r.reference_steer_rad; }}),
                                limits, "steer_rad")),
             limits.contains("steer_rad") ? 3 : 2, stop, stop_t);
  gp << "set title '(c) steering and its limit'\nset xlabel 't (s)'\nset ylabel 'delta (rad)'\n"
     << "plot 'trace.csv' using 1:16 with lines lw 2 lc rgb 'red' title 'applied delta_e', "
        "'' using 1:14 with lines dt 2 lw 2 lc rgb 'black' title 'delta_d'"
     << LimitLines(limits, "steer_rad") << '\n';
  BeginPanel(gp, frame.layout.panels[2], t,
             FitRange(WithLimit(Values(trace, {[](const TraceRow& r) { return r.steer_rate_radps; }}), limits,
                                "steer_rate_radps")),
             limits.contains("steer_rate_radps") ? 2 : 1, stop, stop_t);
  gp << "set title '(d) steering rate and its limit'\nset ylabel 'delta rate (rad/s)'\n"
     << "plot 'trace.csv' using 1:32 with lines lw 2 lc rgb 'red' title 'applied rate'"
     << LimitLines(limits, "steer_rate_radps") << "\nunset multiplot\n";
  return gp.str();
}

}  // namespace internal

std::vector<std::string> PlotSimulation(const SimulationResult& result, const std::string& dir,
                                        const std::string& title, double wheelbase_m) {
  std::filesystem::create_directories(dir);
  WriteFileAtomically((std::filesystem::path(dir) / "trace.csv").string(), TraceCsv(result.trace));
  RunGnuplot(dir, "figure", internal::FigureScript(result, title, wheelbase_m));
  RunGnuplot(dir, "tracking", internal::TrackingScript(result, title));
  return {(std::filesystem::path(dir) / "figure.png").string(), (std::filesystem::path(dir) / "tracking.png").string()};
}

std::vector<std::string> PlotComparison(const Comparison& c, const std::string& dir, const std::string& title) {
  std::filesystem::create_directories(dir);
  std::ostringstream data;
  data.precision(17);
  data << "t_s,rel_W_diff,u_v_diff,u_delta_diff,step_time_table_us,step_time_online_us\n";
  const std::size_t n = std::min(c.table.trace.size(), c.online.trace.size());
  for (std::size_t k = 0; k < n; ++k) {
    const TraceRow& a = c.table.trace[k];
    const TraceRow& b = c.online.trace[k];
    double num = 0, den = 0;
    for (std::size_t i = 0; i < 9; ++i) num += (a.W[i] - b.W[i]) * (a.W[i] - b.W[i]), den += b.W[i] * b.W[i];
    data << a.t_s << ',' << (den > 0 ? std::sqrt(num / den) : 0.0) << ',' << a.u[0] - b.u[0] << ',' << a.u[1] - b.u[1]
         << ',' << a.step_time_s * 1e6 << ',' << b.step_time_s * 1e6 << '\n';
  }
  WriteFileAtomically((std::filesystem::path(dir) / "comparison.csv").string(), data.str());
  std::ostringstream gp;
  gp << "set datafile separator ','\nset key autotitle columnhead\nset terminal pngcairo size 1400,500 font ',10'\n"
     << "set output 'comparison.png'\nset multiplot layout 1,3 title '" << title << "'\n"
     << "set title 'W: table vs online LMI'\nset xlabel 't (s)'\nset ylabel 'relative difference'\n"
     << "plot 'comparison.csv' using 1:2 with lines lw 2 title '|W_t - W_o| / |W_o|'\n"
     << "set title 'u: table loop minus online loop'\nset ylabel 'difference'\n"
     << "plot 'comparison.csv' using 1:3 with lines lw 2 title 'v (m/s)', '' using 1:4 with lines lw 2 title "
        "'delta (rad)'\n"
     << "set title 'step time distribution'\nset xlabel 'step time (us, log)'\nset ylabel 'steps'\nset logscale x\n"
     << "set style fill transparent solid 0.5\nbw(x) = 10**(floor(log10(x)*20)/20.0)\n"
     << "plot 'comparison.csv' using (bw($5)):(1) smooth frequency with boxes title 'table', "
        "'' using (bw($6)):(1) smooth frequency with boxes title 'online LMI'\n"
     << "unset multiplot\n";
  RunGnuplot(dir, "comparison", gp.str());
  return {(std::filesystem::path(dir) / "comparison.png").string()};
}

}  // namespace almmpc
