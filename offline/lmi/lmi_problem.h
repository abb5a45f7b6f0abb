// almmpc — LMI (19) of Theorem 1 as an affine matrix function of its decision variables.
#pragma once

#include <array>
#include <vector>

#include <Eigen/Core>

#include "offline/lmi/lmi_settings.h"
#include "online/model.h"
#include "online/table_interpolation.h"

namespace almmpc {

/// Block layout of the 16×16 matrix of (19): row blocks of sizes 3, 3, 3, 2, 3, 2.
inline constexpr int kLmiSize = 16;
inline constexpr std::array<int, 6> kLmiBlockOffset{0, 3, 6, 9, 11, 14};

/// The scenario constants that LMI (19) depends on (besides the operating point).
struct LmiParameters {
  VehicleParams<double> vehicle;
  std::array<double, 3> q1{2, 2, 2};
  std::array<double, 2> q2{0.05, 0.05};
  double gamma_bar = 0.9;  ///< γ̄
  double error_bound = 1;  ///< Δ_u
  double range = 10;       ///< M_u
  Multiplier multiplier = Multiplier::kIdentity;
  /// D of u = D u′ (quantizer.input_units): the LMI is posed in u′, with B D and D Q2 D.
  std::array<double, 2> input_units{1.0, 1.0};

  /// B of (4) at `op` in the input units: B D.
  Eigen::Matrix<double, 3, 2> ModelB(const OperatingPoint<double>& op) const;
  /// The diagonal of D Q2 D.
  std::array<double, 2> ScaledQ2() const {
    return {q2[0] * input_units[0] * input_units[0], q2[1] * input_units[1] * input_units[1]};
  }

  /// γ̃ = 1/(γ̄(1−γ̄)), the factor of W̄ in Π₃ (the paper reuses the symbol γ̄ for it).
  double GammaTilde() const { return 1.0 / (gamma_bar * (1.0 - gamma_bar)); }
  /// ν′ < m · M_u²/Δ_u² is α_u < 1.
  double NuBoundPerM() const { return range * range / (error_bound * error_bound); }
};

/// The decision variables of (19) with Lemma 1's multiplier M = mI: W̄ (3×3 symmetric),
/// S̄ = S W̄ (2×3), ν′ = m/τ (the last block is −ν′I) and m (fixed to 1 for `identity`).
struct LmiVariables {
  Eigen::Matrix3d Wbar = Eigen::Matrix3d::Identity();
  Eigen::Matrix<double, 2, 3> Sbar = Eigen::Matrix<double, 2, 3>::Zero();
  double nu = 1;
  double m = 1;

  /// W = W̄⁻¹, the terminal weight of (10).
  Eigen::Matrix3d W() const;
  /// K = S̄ W̄⁻¹, the certified state-feedback gain.
  Eigen::Matrix<double, 2, 3> K() const;
  /// α_u = Δ_u² ν′ / (m M_u²) (docs/design.md §4; with m = 1, α_u = Δ_u² ν / M_u²).
  double AlphaU(const LmiParameters& p) const { return p.error_bound * p.error_bound * nu / (m * p.range * p.range); }
  /// τ = Δ_u²/(α_u M_u²) = m/ν′.
  double Tau() const { return m / nu; }
};

/// Number of scalar decision variables: 6 (W̄) + 6 (S̄) + 1 (ν′) [+ 1 (m) for `scalar`].
int NumLmiVariables(Multiplier multiplier);
/// Decision vector layout: W̄ upper triangle (00, 01, 02, 11, 12, 22), S̄ row-major, ν′, [m].
Eigen::VectorXd PackLmiVariables(const LmiVariables& v, Multiplier multiplier);
LmiVariables UnpackLmiVariables(const Eigen::Ref<const Eigen::VectorXd>& x, Multiplier multiplier);

/// The 16×16 matrix of (19), with the multiplier extension, evaluated by the formula:
///   [ −W̄                                                  ]
///   [ A W̄ + γ̄ B S̄   −(W̄ − m γ̄² B Bᵀ)                        ]
///   [ B S̄            m γ̄ B Bᵀ    −(γ̃ W̄ − m B Bᵀ)             ]   ≤ 0,
///   [ S̄              0           0        −Q₂⁻¹              ]
///   [ W̄              0           0        0      −Q₁⁻¹       ]
///   [ S̄              0           0        0      0     −ν′ I ]
/// symmetric (the upper triangle mirrors the lower).
Eigen::MatrixXd LmiMatrix(const LmiParameters& p, const OperatingPoint<double>& op, const LmiVariables& v);
/// The same matrix for given model matrices A_k, B_k (LmiMatrix passes ErrorModelA/B at op).
/// It is linear in A, and in B except for the m·B·Bᵀ terms: the certifier expands it so.
Eigen::MatrixXd LmiMatrixFromModel(const LmiParameters& p, const Eigen::Matrix3d& a,
                                   const Eigen::Matrix<double, 3, 2>& b, const LmiVariables& v);

/// G(x) = G₀ + Σᵢ xᵢ Gᵢ.
struct AffineMatrix {
  Eigen::MatrixXd constant;
  std::vector<Eigen::MatrixXd> terms;
  Eigen::MatrixXd Evaluate(const Eigen::VectorXd& x) const;
};

/// LMI (19) at one operating point, as affine data for a solver.
struct LmiProblem {
  LmiParameters params;
  OperatingPoint<double> op;
  Multiplier multiplier = Multiplier::kIdentity;
  AffineMatrix lmi;   ///< M(x), 16×16: feasible when M(x) ≤ −margin I.
  AffineMatrix wbar;  ///< W̄(x), 3×3 (its log det enters the analytic center).
  /// Strict scalar bounds gⱼ(x) = offset + coefficientsᵀx > 0: ν′ > 0, m M_u²/Δ_u² − ν′ > 0
  /// (α_u < 1), and m > 0 for `scalar`.
  std::vector<std::pair<double, Eigen::VectorXd>> scalar_bounds;
  int NumVariables() const { return static_cast<int>(lmi.terms.size()); }
};

LmiProblem AssembleLmi(const LmiParameters& params, const OperatingPoint<double>& op);

/// Largest eigenvalue of M(x), computed independently of any solver (Eigen's symmetric
/// eigensolver) — the certificate.
double LmiMaxEigenvalue(const LmiParameters& p, const OperatingPoint<double>& op, const LmiVariables& v);

/// Smallest scalar-bound slack min(ν′, m M²/Δ² − ν′, m): positive iff 0 < α_u < 1 and m > 0.
double ScalarBoundSlack(const LmiParameters& p, const LmiVariables& v);

}  // namespace almmpc
