#include "sim/plot.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "offline/scenario/json_output.h"

namespace almmpc {
namespace {

void RunGnuplot(const std::string& dir, const std::string& script) {
  const std::string path = (std::filesystem::path(dir) / "plot.gp").string();
  {
    std::ofstream out(path);
    out << script;
  }
  const std::string command = "cd '" + dir + "' && gnuplot plot.gp 2>gnuplot.log";
  if (std::system(command.c_str()) != 0) {
    throw std::runtime_error("gnuplot failed; see " + (std::filesystem::path(dir) / "gnuplot.log").string());
  }
}

// tracking.png: the trajectory with the cone gates of a lane change, the lateral error to the track
// against the distance driven, and the applied steering and its rate against their limits.
std::string PlotTracking(const SimulationResult& result, const std::string& dir, const std::string& title) {
  const nlohmann::json& summary = result.summary;
  std::ostringstream gp;
  gp.precision(17);
  gp << "set datafile separator ','\nset key autotitle columnhead\nset terminal pngcairo size 1400,1000 font ',10'\n"
     << "set output 'tracking.png'\nset multiplot layout 2,2 title '" << title << "'\n";
  int object = 1;
  if (summary.contains("gates")) {
    // Each gate as its two cone lines.
    for (const nlohmann::json& g : summary["gates"]) {
      const double x0 = g["x_start_m"], x1 = g["x_end_m"], yc = g["y_center_m"], w = g["width_m"];
      gp << "set object " << object++ << " rect from " << x0 << ',' << yc - w / 2 << " to " << x1 << ',' << yc + w / 2
         << " fs empty border rgb 'orange' lw 2\n";
    }
  }
  gp << "set title '(a) trajectory" << (summary.contains("gates") ? " and gates" : "")
     << "'\n"
     // A lane change is 150 m long and 5 m wide: equal axes would hide the gates.
     << "set xlabel 'x (m)'\nset ylabel 'y (m)'\n"
     << (summary.contains("gates") ? "" : "set size ratio -1\n")
     << "plot 'trace.csv' using 2:3 with lines lw 2 lc rgb 'black' title 'reference', "
        "'' using 5:6 with lines dt 2 lw 2 lc rgb 'red' title 'vehicle (rear axle)'\n"
     << "unset object\nset size noratio\nset title '(b) lateral error to the track'\n"
     << "set xlabel 'distance along the track (m)'\nset ylabel 'lateral error (m), > 0 left'\n"
     << "plot 'trace.csv' using 31:26 with lines lw 2 lc rgb 'red' title 'lateral error'\n";
  const nlohmann::json& limits = summary["limits"];
  gp << "set title '(c) steering and its limit'\nset xlabel 't (s)'\nset ylabel 'delta (rad)'\n"
     << "plot 'trace.csv' using 1:16 with lines lw 2 lc rgb 'red' title 'applied delta_e', "
        "'' using 1:14 with lines dt 2 lw 2 lc rgb 'black' title 'delta_d'";
  if (limits.contains("steer_rad")) {
    const double d = limits["steer_rad"];
    gp << ", " << d << " with lines lc rgb 'blue' title 'limit', " << -d << " with lines lc rgb 'blue' notitle";
  }
  gp << "\nset title '(d) steering rate and its limit'\nset ylabel 'delta rate (rad/s)'\n"
     << "plot 'trace.csv' using 1:32 with lines lw 2 lc rgb 'red' title 'applied rate'";
  if (limits.contains("steer_rate_radps")) {
    const double r = limits["steer_rate_radps"];
    gp << ", " << r << " with lines lc rgb 'blue' title 'limit', " << -r << " with lines lc rgb 'blue' notitle";
  }
  gp << "\nunset multiplot\n";
  RunGnuplot(dir, gp.str());
  return (std::filesystem::path(dir) / "tracking.png").string();
}

}  // namespace

std::vector<std::string> PlotSimulation(const SimulationResult& result, const std::string& dir,
                                        const std::string& title, double wheelbase_m) {
  std::filesystem::create_directories(dir);
  WriteFileAtomically((std::filesystem::path(dir) / "trace.csv").string(), TraceCsv(result.trace));
  std::ostringstream gp;
  gp << "set datafile separator ','\nset key autotitle columnhead\nset terminal pngcairo size 1400,1000 font ',10'\n"
     << "set output 'figure.png'\nset multiplot layout 2,2 title '" << title << "'\n"
     << "set title '(a) trajectory'\nset xlabel 'x (m)'\nset ylabel 'y (m)'\nset size ratio -1\n"
     << "plot 'trace.csv' using 2:3 with lines lw 2 lc rgb 'black' title 'reference', "
        "'' using 5:6 with lines dt 2 lw 2 lc rgb 'red' title 'vehicle', "
        "'' every ::0::0 using 5:6 with points pt 6 ps 3 lc rgb 'blue' title 'start'\n"
     << "set size noratio\nset title '(b) tracking error'\nset xlabel 't (s)'\nset ylabel 'error'\n"
     << "plot 'trace.csv' using 1:8 with lines lw 2 lc rgb 'red' title 'x error (m)', "
        "'' using 1:9 with lines lw 2 lc rgb 'black' title 'y error (m)', "
        "'' using 1:10 with lines lw 2 lc rgb 'blue' title 'heading error (rad)'\n"
     << "set title '(c) velocities (axis clipped to [-3, 3]; trace.csv has the values)'\n"
     << "set ylabel 'v (m/s), omega (rad/s)'\nset yrange [-3<*:*<3]\n"
     << "l = " << wheelbase_m << "  # omega = v tan(delta) / l\n"
     << "plot 'trace.csv' using 1:15 with lines lw 2 lc rgb 'red' title 'v_e', "
        "'' using 1:13 with lines dt 2 lw 2 lc rgb 'black' title 'v_d', "
        "'' using 1:($15*tan($16)/l) with lines lw 2 lc rgb 'blue' title 'omega_e', "
        "'' using 1:($13*tan($14)/l) with lines dt 2 lw 2 lc rgb 'dark-green' title 'omega_d'\n"
     << "set title '(d) cost J of (18)'\nset ylabel 'J'\nset autoscale y\n"
     << "plot 'trace.csv' using 1:21 with lines lw 2 lc rgb 'black' title 'J'\n"
     << "unset multiplot\n";
  RunGnuplot(dir, gp.str());
  return {(std::filesystem::path(dir) / "figure.png").string(), PlotTracking(result, dir, title)};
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
  RunGnuplot(dir, gp.str());
  return {(std::filesystem::path(dir) / "comparison.png").string()};
}

}  // namespace almmpc
