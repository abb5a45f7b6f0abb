#include "sim/trace.h"

#include <sstream>

namespace almmpc {

std::string TraceCsv(const std::vector<TraceRow>& trace) {
  std::ostringstream o;
  o.precision(17);
  o << "t_s,x_d_m,y_d_m,phi_d_rad,x_e_m,y_e_m,phi_e_rad,err_x_m,err_y_m,err_phi_rad,u_v_mps,u_delta_rad,v_d_mps,"
       "delta_d_rad,v_e_mps,delta_e_rad,gamma,mu,lambda,iterations,cost_J,status,step_time_s,alpha_u,track_s_m,"
       "lateral_m,track_heading_err_rad,schedule_status,limits_active,projected,track_progress_m,steer_rate_radps,"
       "steer_ff_rad,heading_offset_rad\n";
  for (const TraceRow& r : trace) {
    o << r.t_s << ',' << r.reference[0] << ',' << r.reference[1] << ',' << r.reference[2] << ',' << r.vehicle[0] << ','
      << r.vehicle[1] << ',' << r.vehicle[2] << ',' << r.error[0] << ',' << r.error[1] << ',' << r.error[2] << ','
      << r.u[0] << ',' << r.u[1] << ',' << r.reference_speed_mps << ',' << r.reference_steer_rad << ',' << r.speed_mps
      << ',' << r.steer_rad << ',' << r.gamma << ',' << r.mu << ',' << r.lambda << ',' << r.iterations << ',' << r.cost
      << ',' << r.status << ',' << r.step_time_s << ',' << r.alpha_u << ',' << r.track_s_m << ',' << r.lateral_error_m
      << ',' << r.track_heading_error_rad << ',' << r.schedule_status << ',' << r.limits_active << ',' << r.projected
      << ',' << r.track_progress_m << ',' << r.steer_rate_radps << ',' << r.steer_feedforward_rad << ','
      << r.heading_offset_rad << '\n';
  }
  return o.str();
}

}  // namespace almmpc
