#include "offline/lmi/lmi_problem.h"

#include <algorithm>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>

namespace almmpc {

Eigen::Matrix3d LmiVariables::W() const { return Wbar.inverse(); }

Eigen::Matrix<double, 2, 3> LmiVariables::K() const {
  // K = S̄ W̄⁻¹, i.e. Kᵀ solves W̄ Kᵀ = S̄ᵀ (W̄ symmetric).
  return Wbar.ldlt().solve(Sbar.transpose()).transpose();
}

int NumLmiVariables(Multiplier multiplier) { return multiplier == Multiplier::kScalar ? 14 : 13; }

Eigen::VectorXd PackLmiVariables(const LmiVariables& v, Multiplier multiplier) {
  Eigen::VectorXd x(NumLmiVariables(multiplier));
  int k = 0;
  for (int i = 0; i < 3; ++i)
    for (int j = i; j < 3; ++j) x[k++] = v.Wbar(i, j);
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 3; ++j) x[k++] = v.Sbar(i, j);
  x[k++] = v.nu;
  if (multiplier == Multiplier::kScalar) x[k++] = v.m;
  return x;
}

LmiVariables UnpackLmiVariables(const Eigen::Ref<const Eigen::VectorXd>& x, Multiplier multiplier) {
  LmiVariables v;
  int k = 0;
  for (int i = 0; i < 3; ++i)
    for (int j = i; j < 3; ++j) v.Wbar(i, j) = v.Wbar(j, i) = x[k++];
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 3; ++j) v.Sbar(i, j) = x[k++];
  v.nu = x[k++];
  v.m = multiplier == Multiplier::kScalar ? x[k++] : 1.0;
  return v;
}

Eigen::MatrixXd LmiMatrix(const LmiParameters& p, const OperatingPoint<double>& op, const LmiVariables& v) {
  return LmiMatrixFromModel(p, ErrorModelA(op, p.vehicle), p.ModelB(op), v);
}

Eigen::Matrix<double, 3, 2> LmiParameters::ModelB(const OperatingPoint<double>& op) const {
  return ErrorModelB(op, vehicle) * Eigen::Vector2d(input_units[0], input_units[1]).asDiagonal();
}

Eigen::MatrixXd LmiMatrixFromModel(const LmiParameters& p, const Eigen::Matrix3d& a,
                                   const Eigen::Matrix<double, 3, 2>& b, const LmiVariables& v) {
  const Eigen::Matrix3d bbt = b * b.transpose();
  const double g = p.gamma_bar;
  const auto& o = kLmiBlockOffset;
  Eigen::MatrixXd lower = Eigen::MatrixXd::Zero(kLmiSize, kLmiSize);
  lower.block<3, 3>(o[0], o[0]) = -v.Wbar;
  lower.block<3, 3>(o[1], o[0]) = a * v.Wbar + g * b * v.Sbar;
  lower.block<3, 3>(o[1], o[1]) = -(v.Wbar - v.m * g * g * bbt);
  lower.block<3, 3>(o[2], o[0]) = b * v.Sbar;
  lower.block<3, 3>(o[2], o[1]) = v.m * g * bbt;
  lower.block<3, 3>(o[2], o[2]) = -(p.GammaTilde() * v.Wbar - v.m * bbt);
  lower.block<2, 3>(o[3], o[0]) = v.Sbar;
  const std::array<double, 2> q2 = p.ScaledQ2();
  lower.block<2, 2>(o[3], o[3]) = -Eigen::Vector2d(1.0 / q2[0], 1.0 / q2[1]).asDiagonal().toDenseMatrix();
  lower.block<3, 3>(o[4], o[0]) = v.Wbar;
  lower.block<3, 3>(o[4], o[4]) =
      -Eigen::Vector3d(1.0 / p.q1[0], 1.0 / p.q1[1], 1.0 / p.q1[2]).asDiagonal().toDenseMatrix();
  lower.block<2, 3>(o[5], o[0]) = v.Sbar;
  lower.block<2, 2>(o[5], o[5]) = -v.nu * Eigen::Matrix2d::Identity();
  // Mirror the lower block triangle. The diagonal blocks are stored whole in `lower`, so
  // lower + lowerᵀ doubles them: halve them back (this also symmetrises their rounding).
  Eigen::MatrixXd m = lower + lower.transpose();
  const std::array<int, 6> size{3, 3, 3, 2, 3, 2};
  for (int b = 0; b < 6; ++b) m.block(o[b], o[b], size[b], size[b]) *= 0.5;
  return m;
}

Eigen::MatrixXd AffineMatrix::Evaluate(const Eigen::VectorXd& x) const {
  Eigen::MatrixXd out = constant;
  for (std::size_t i = 0; i < terms.size(); ++i) out += x[static_cast<Eigen::Index>(i)] * terms[i];
  return out;
}

LmiProblem AssembleLmi(const LmiParameters& params, const OperatingPoint<double>& op) {
  LmiProblem problem;
  problem.params = params;
  problem.op = op;
  problem.multiplier = params.multiplier;
  const int n = NumLmiVariables(params.multiplier);
  // M is affine in x; with m fixed at 1 (identity) the constant part carries the m-terms.
  // Evaluate the formula at 0 and at the unit vectors: Mᵢ = M(eᵢ) − M(0) exactly, since
  // every entry is affine in x (the formula has no products of decision variables).
  Eigen::VectorXd zero = Eigen::VectorXd::Zero(n);
  problem.lmi.constant = LmiMatrix(params, op, UnpackLmiVariables(zero, params.multiplier));
  problem.wbar.constant = Eigen::Matrix3d::Zero();
  for (int i = 0; i < n; ++i) {
    Eigen::VectorXd e = zero;
    e[i] = 1;
    const LmiVariables vi = UnpackLmiVariables(e, params.multiplier);
    problem.lmi.terms.push_back(LmiMatrix(params, op, vi) - problem.lmi.constant);
    problem.wbar.terms.push_back(i < 6 ? Eigen::MatrixXd(vi.Wbar) : Eigen::MatrixXd::Zero(3, 3));
  }
  const int nu_index = kValueNu;
  Eigen::VectorXd c = Eigen::VectorXd::Zero(n);
  c[nu_index] = 1;
  problem.scalar_bounds.push_back({0.0, c});  // ν′ > 0
  c[nu_index] = -1;
  if (params.multiplier == Multiplier::kScalar) {
    c[kValueM] = params.NuBoundPerM();
    problem.scalar_bounds.push_back({0.0, c});  // m M²/Δ² − ν′ > 0
    Eigen::VectorXd cm = Eigen::VectorXd::Zero(n);
    cm[kValueM] = 1;
    problem.scalar_bounds.push_back({0.0, cm});  // m > 0
  } else {
    problem.scalar_bounds.push_back({params.NuBoundPerM(), c});  // M²/Δ² − ν > 0
  }
  return problem;
}

double LmiMaxEigenvalue(const LmiParameters& p, const OperatingPoint<double>& op, const LmiVariables& v) {
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> solver(LmiMatrix(p, op, v), Eigen::EigenvaluesOnly);
  return solver.eigenvalues().maxCoeff();
}

double ScalarBoundSlack(const LmiParameters& p, const LmiVariables& v) {
  return std::min({v.nu, v.m * p.NuBoundPerM() - v.nu, v.m});
}

}  // namespace almmpc
