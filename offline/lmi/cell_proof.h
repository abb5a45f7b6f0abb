// almmpc — a proof that the interpolated LMI (19) holds over a whole table cell, not only at
// sub-points: a rigorous upper bound on λ_max over a box of operating points, by a
// preconditioned perturbation bound (docs/lmi.md §"Proven certification").
//
// At heading 0 (a reduced table) a cell is a box [v₀, v₁] × [δ₀, δ₁]. With linear
// interpolation the decision vector x(z) is bilinear on the box, and LMI (19) is
//   M(z) = M₀ + Σ_t c_t(z) H_t,
// where the H_t are constant matrices and each coefficient c_t is x_i, x_i·a_e, x_i·b_e or
// m·b_e·b_f with a_e, b_e the entries of A_k, B_k (LmiExpansion). For a box with centre z_c,
// A_c = −M(z_c) = V Λ Vᵀ and X = V Λ^{-1/2}:
//   Xᵀ(−M(z))X = I + E₀ − Σ_t (c_t(z) − c_t(z_c)) XᵀH_tX,   E₀ = XᵀA_cX − I (rounding),
// so ‖·−I‖ ≤ r := ‖E₀‖∞ + ‖Σ_t Δ_t |XᵀH_tX|‖∞ + (rounding slack), Δ_t ≥ sup |c_t(z) − c_t(z_c)|.
// If r < 1 then −M(z) ≥ (1 − r) X^{-T}X^{-1} ≥ (1 − r)/‖XᵀX‖∞ · I for every z in the box:
// λ_max(M(z)) ≤ −(1 − r)/‖XᵀX‖∞. The congruence by X keeps the near-null direction of (19)
// (its lateral-position eigenvalue is O(v_d² T²)) exact, which interval arithmetic on M would
// lose; the enclosures Δ_t are first order in the box size, so bisection converges.
#pragma once

#include <array>
#include <vector>

#include <Eigen/Core>

#include "offline/lmi/lmi_problem.h"

namespace almmpc {

/// LMI (19) as M₀ + Σ_t c_t H_t over the entries of A_k, B_k and the decision vector.
struct LmiExpansion {
  struct Term {
    int x = -1;                                ///< index of the decision value (kTableValues layout), −1: none
    int a = -1;                                ///< index of the A_k entry (row-major 3×3), −1: none
    int b1 = -1;                               ///< index of a B_k entry (row-major 3×2), −1: none
    int b2 = -1;                               ///< a second B_k entry (the m·B·Bᵀ terms), −1: none
    std::vector<std::pair<int, int>> nonzero;  ///< (row, column) of the nonzero entries of H
    std::vector<double> value;                 ///< H at those entries
  };
  Eigen::MatrixXd constant;  ///< M₀
  std::vector<Term> terms;

  /// Extracts the expansion from LmiMatrixFromModel by evaluating it at unit entries.
  static LmiExpansion Build(const LmiParameters& params);
  /// M for given A, B and decision values (the expansion summed; equals LmiMatrixFromModel).
  Eigen::MatrixXd Evaluate(const Eigen::Matrix3d& a, const Eigen::Matrix<double, 3, 2>& b,
                           const std::array<double, kTableValues>& x) const;
};

/// One cell of a reduced table with linear interpolation: its node values and its box.
struct CellData {
  double v0 = 0, v1 = 0;  ///< speed range (v0 == v1 for a constant axis)
  double d0 = 0, d1 = 0;  ///< steering range
  /// Node values x at (v0, d0), (v1, d0), (v0, d1), (v1, d1).
  std::array<std::array<double, kTableValues>, 4> node;
  /// x(z) at fractions (f, g) of the cell, bilinear.
  std::array<double, kTableValues> At(double f, double g) const;
  OperatingPoint<double> OpAt(double f, double g) const;
};

/// Result of bounding one sub-box [f0, f1] × [g0, g1] of a cell.
struct BoxBound {
  /// λ_max(M) at the box centre (Eigen) — if it exceeds −margin, the centre is a counterexample.
  double center_max_eig = 0;
  OperatingPoint<double> center;
  bool bounded = false;  ///< r < 1: `bound` holds over the whole box
  double r = 0;          ///< the perturbation radius of the preconditioned matrix
  double bound = 0;      ///< upper bound on λ_max(M(z)) over the box (valid when bounded)
};

BoxBound BoundBox(const LmiExpansion& expansion, const LmiParameters& params, const CellData& cell, double f0,
                  double f1, double g0, double g1);

/// Enclosure [lo, hi] of each entry of A_k and B_k (heading 0) over a box of (v, δ). Every
/// entry of (3)–(4) at heading 0 is monotone in v_d and either monotone in δ_d or extremal at
/// δ_d = 0 (1/cos²), so the corners and the δ = 0 edge points enclose it; widened for rounding.
struct ModelEnclosure {
  std::array<double, 9> a_lo, a_hi;
  std::array<double, 6> b_lo, b_hi;
};
ModelEnclosure EncloseModel(const LmiParameters& params, double v0, double v1, double d0, double d1);

}  // namespace almmpc
