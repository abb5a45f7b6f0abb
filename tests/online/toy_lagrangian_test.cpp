// Section 4's toy problem: min x + √3 y s.t. x² + y² = 1, optimum x* = (−1/2, −√3/2).
// The paper's Figure 2 compares the minimiser of the Lagrangian L(x, y, λ) (LM) with that of
// the augmented Lagrangian L_σ(x, y, λ) (ALM) at λ = 0.9, σ = 2. Both minimisers lie on the
// ray through x* (the objective's gradient is along it), at radius s: LM s = 1/λ; ALM solves
// −2 + 2λs + 2σ s(s² − 1) = 0.
#include <cmath>
#include <iostream>

#include <catch2/catch.hpp>

TEST_CASE("LM vs ALM on the toy problem of Section 4 (lambda = 0.9, sigma = 2)", "[paper][toy]") {
  const double lambda = 0.9, sigma = 2.0;
  const double lm_radius = 1.0 / lambda;
  double s = 1.0;  // Newton on the ALM stationarity condition along the ray
  for (int i = 0; i < 50; ++i) {
    const double g = -2 + 2 * lambda * s + 2 * sigma * s * (s * s - 1);
    const double h = 2 * lambda + 2 * sigma * (3 * s * s - 1);
    s -= g / h;
  }
  const double alm_residual = -2 + 2 * lambda * s + 2 * sigma * s * (s * s - 1);
  // Distance to x* of a point s·x* on the ray is |s − 1| (‖x*‖ = 1).
  const double lm_distance = std::abs(lm_radius - 1), alm_distance = std::abs(s - 1);
  std::cout << "toy problem: LM minimiser at radius " << lm_radius << " (distance to x* " << lm_distance
            << "), ALM minimiser at radius " << s << " (distance " << alm_distance << ")\n";
  CHECK(std::abs(alm_residual) < 1e-14);
  // The ALM's second-order condition holds (a minimiser, not a saddle).
  CHECK(2 * lambda + 2 * sigma * (3 * s * s - 1) > 0);
  CHECK(alm_distance < lm_distance);  // the paper's claim
  CHECK(alm_distance == Approx(0.0199190961).epsilon(1e-8));
  CHECK(lm_distance == Approx(1.0 / 9.0).epsilon(1e-12));
}
