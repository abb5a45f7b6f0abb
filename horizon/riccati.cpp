// almmpc — the Riccati path of Algorithm 1 and `newton` (see riccati.h).
#include "horizon/riccati.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace almmpc {

namespace {
// Refinement against M while the residual shrinks: a few corrections reach the rounding of the
// product; the cap only bounds the step's time when it stagnates slowly.
constexpr int kMaxRefinementSteps = 8;

// The lower Cholesky factor of a symmetric 2×2 matrix; false unless it is positive definite.
bool Cholesky2(const InputWeight<double>& g, InputWeight<double>* l) {
  if (!(g(0, 0) > 0.0)) return false;
  const double l00 = std::sqrt(g(0, 0));
  const double l10 = g(1, 0) / l00;
  const double d = g(1, 1) - l10 * l10;
  if (!(d > 0.0) || !std::isfinite(d)) return false;
  *l << l00, 0.0, l10, std::sqrt(d);
  return true;
}

// x ← (L Lᵀ)⁻¹ x for the lower 2×2 factor L (one column or several).
template <typename Columns>
void CholeskySolve2(const InputWeight<double>& l, Columns& x) {
  for (int c = 0; c < x.cols(); ++c) {
    const double y0 = x(0, c) / l(0, 0);
    const double y1 = (x(1, c) - l(1, 0) * y0) / l(1, 1);
    x(1, c) = y1 / l(1, 1);
    x(0, c) = (y0 - l(1, 0) * x(1, c)) / l(0, 0);
  }
}

}  // namespace

RiccatiHorizonAlm::RiccatiHorizonAlm(int horizon) : SimulatedHorizonKernel(horizon, "RiccatiHorizonAlm") {
  gain_.assign(horizon, Gain::Zero());
  pivot_.assign(horizon, InputWeight<double>::Identity());
  for (Vector* v : {&rhs_, &feedforward_, &product_, &residual_, &correction_, &work_in_, &work_out_})
    *v = Vector::Zero(nu_);
  for (Vector* v : {&free_, &trajectory_, &weighted_}) *v = Vector::Zero(nc_);
}

bool RiccatiHorizonAlm::Prepare(const StateVector<double>& x) {
  PrepareBlocks(x);
  StateVector<double> z = x;
  for (int b = 0; b <= horizon_; ++b) {
    free_.segment<kStateDim>(kStateDim * b) = z;
    if (b < horizon_) z = model_->StageA(b) * z;
  }
  return internal::AllFinite(free_);
}

bool RiccatiHorizonAlm::Factor(double offset, double diagonal) {
  const HorizonModel<double>& m = *model_;
  omega_q1_ = BlockWeight(m.q1_vectors, m.q1_values, offset);
  omega_w_ = BlockWeight(m.w_vectors, m.w_values, offset);
  input_weight_ = m.Q2;
  input_weight_.diagonal().array() += diagonal;
  // Backward: the pivots G_k and gains K_k, with P_{k+1} the cost-to-go of the stages after k.
  StateMatrix<double> p = omega_w_;
  for (int k = horizon_ - 1; k >= 0; --k) {
    const StateMatrix<double>& a = m.StageA(k);
    const InputMatrix<double>& b = m.StageB(k);
    const Eigen::Matrix<double, kInputDim, kStateDim> btp = b.transpose() * p;
    InputWeight<double> g = input_weight_ + btp * b;
    g(0, 1) = g(1, 0) = 0.5 * (g(0, 1) + g(1, 0));
    if (!Cholesky2(g, &pivot_[k])) return false;
    const Gain h = btp * a;
    Gain& gain = gain_[k];
    gain = -h;
    CholeskySolve2(pivot_[k], gain);
    if (k >= 1) {
      StateMatrix<double> next = Omega(k) + a.transpose() * p * a + h.transpose() * gain;
      p = 0.5 * (next + next.transpose());
      if (!internal::AllFinite(p)) return false;
    }
  }
  // The right-hand side −Fᵀω(λ)Φx.
  ApplyWeightedTranspose(OperatorOf(m), free_, rhs_);
  rhs_ = -rhs_;
  return internal::AllFinite(rhs_);
}

void RiccatiHorizonAlm::ApplyWeightedTranspose(const PredictionOperator<double>& op, const Vector& states,
                                               Vector& out) {
  weighted_.head<kStateDim>().setZero();
  for (int k = 1; k <= horizon_; ++k)
    weighted_.segment<kStateDim>(kStateDim * k).noalias() = Omega(k) * states.segment<kStateDim>(kStateDim * k);
  op.ApplyTranspose(weighted_, out);
}

void RiccatiHorizonAlm::SolveOnce(const Vector& v, Vector& w) {
  const HorizonModel<double>& m = *model_;
  StateVector<double> s = StateVector<double>::Zero();  // the cost-to-go's linear term
  for (int k = horizon_ - 1; k >= 0; --k) {
    const InputVector<double> e = m.StageB(k).transpose() * s - v.segment<kInputDim>(kInputDim * k);
    InputVector<double> ff = -e;
    CholeskySolve2(pivot_[k], ff);
    feedforward_.segment<kInputDim>(kInputDim * k) = ff;
    s = m.StageA(k).transpose() * s + gain_[k].transpose() * e;
  }
  StateVector<double> z = StateVector<double>::Zero();
  for (int k = 0; k < horizon_; ++k) {
    const InputVector<double> wk = gain_[k] * z + feedforward_.segment<kInputDim>(kInputDim * k);
    w.segment<kInputDim>(kInputDim * k) = wk;
    z = m.StageA(k) * z + m.StageB(k) * wk;
  }
}

void RiccatiHorizonAlm::Multiply(const Vector& w, Vector& out) {
  const PredictionOperator<double> op = OperatorOf(*model_);
  op.Apply(w, trajectory_);
  ApplyWeightedTranspose(op, trajectory_, out);
  for (int k = 0; k < horizon_; ++k)
    out.segment<kInputDim>(kInputDim * k).noalias() += input_weight_ * w.segment<kInputDim>(kInputDim * k);
}

void RiccatiHorizonAlm::SolveRefined(const Vector& v, Vector& w, int max_steps) {
  SolveOnce(v, w);
  const double floor = 2.0 * std::numeric_limits<double>::epsilon() * v.lpNorm<Eigen::Infinity>();
  double previous = std::numeric_limits<double>::infinity();
  int steps = 0;
  for (; steps < max_steps; ++steps) {
    Multiply(w, product_);
    residual_ = v - product_;
    const double norm = residual_.lpNorm<Eigen::Infinity>();
    if (!(norm > floor) || !(norm < previous)) break;  // also stops on NaN
    previous = norm;
    SolveOnce(residual_, correction_);
    w += correction_;
  }
  refinement_steps_ = std::max(refinement_steps_, steps);
}

void RiccatiHorizonAlm::SolveInputs(Vector& v, int max_steps) {
  work_in_ = v;
  SolveRefined(work_in_, work_out_, max_steps);
  v = work_out_;
}

bool RiccatiHorizonAlm::Solve() {
  SolveRefined(rhs_, u_, kMaxRefinementSteps);
  if (limits_ != nullptr) {
    const HorizonQpResult& qp = limits_->Refine([&](Vector& v) { SolveInputs(v, kMaxRefinementSteps); }, &u_);
    if (!QpSolved(qp.status)) return false;
  }
  SimulateStates();
  return true;
}

}  // namespace almmpc
