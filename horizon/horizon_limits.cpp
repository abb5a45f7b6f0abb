// almmpc — HorizonLimits (see horizon_limits.h).
#include "horizon/horizon_limits.h"

#include <stdexcept>
#include <string>

namespace almmpc {

HorizonLimits::HorizonLimits(int horizon) : horizon_(horizon), nu_(kInputDim * horizon) {
  if (horizon < 1)
    throw std::invalid_argument("HorizonLimits: the horizon must be at least 1, got " + std::to_string(horizon));
  rows_.rows.resize(6 * static_cast<std::size_t>(horizon));
  result_.active.assign(nu_, 0);
  result_.multipliers.assign(nu_, 0.0);
  warm_.assign(nu_, 0);
  work_.g_inv_c = Matrix::Zero(nu_, nu_);
  work_.s = Matrix::Zero(nu_, nu_);
  for (Vector* v : {&work_.w, &work_.c_p, &work_.r, &work_.z, &mu_}) *v = Vector::Zero(nu_);
}

void HorizonLimits::BeginStep(const InputLimits<double>& limits, const Vector& speeds_mps, const Vector& steers_rad,
                              double sample_time_s, double previous_steer_rad, int prediction_step) {
  const int old_count = rows_.count, old_stride = rows_per_stage_;
  rows_.count = 0;
  step_changes_ = 0;
  if (speeds_mps.size() == horizon_ && steers_rad.size() == horizon_)
    AddInputConstraints(limits, horizon_, speeds_mps, steers_rad, sample_time_s, previous_steer_rad, &rows_,
                        prediction_step);
  // The layout is uniform when every stage has the same rows, in the same order (AddInputConstraints
  // writes them stage by stage): then row j of stage i is row j − stride of stage i − 1.
  rows_per_stage_ = rows_.count % horizon_ == 0 ? rows_.count / horizon_ : 0;
  for (int i = 0; i < rows_.count && rows_per_stage_ > 0; ++i)
    if (rows_.rows[i].index[0] / kInputDim != i / rows_per_stage_) rows_per_stage_ = 0;
  // The last step's active set, one stage on: stage 0's rows (the input applied) leave it.
  int kept = 0;
  if (rows_per_stage_ > 0 && rows_.count == old_count && old_stride == rows_per_stage_) {
    for (int k = 0; k < warm_count_; ++k)
      if (warm_[k] >= rows_per_stage_) warm_[kept++] = warm_[k] - rows_per_stage_;
  }
  warm_count_ = kept;
}

bool HorizonLimits::ProjectOnActive(Vector* z) {
  // z − G⁻¹C_Aᵀ(C_A G⁻¹C_Aᵀ)⁻¹C_A z: the dual method's step direction with w = z (it reads w in
  // full before it writes z, so the alias is safe).
  return internal::DualStepDirection(rows_, result_, work_.g_inv_c, *z, &work_.s, &mu_, z);
}

}  // namespace almmpc
