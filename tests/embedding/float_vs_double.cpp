// Float vs double generated tables of Example 1: lookup and first control input differences.
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "Example1CircleTable.hpp"
#include "Example1CircleTableFloat.hpp"

int main() {
  double worst_w = 0, worst_alpha = 0;
  for (int i = 0; i < 1000; ++i) {
    const double phi = 2 * 3.14159265358979323846 * i / 1000.0 + 0.0123;
    const auto d = Example1CircleTable::Lookup(phi, Example1CircleTable::kSpeedMin, Example1CircleTable::kSteerMin);
    const auto f = Example1CircleTableFloat::Lookup(static_cast<float>(phi), Example1CircleTableFloat::kSpeedMin,
                                                    Example1CircleTableFloat::kSteerMin);
    if (!d.valid || !f.valid) {
      std::printf("invalid lookup at phi = %g\n", phi);
      return 1;
    }
    double num = 0, den = 0;
    for (int k = 0; k < 9; ++k) num += (f.W[k] - d.W[k]) * (f.W[k] - d.W[k]), den += d.W[k] * d.W[k];
    worst_w = std::max(worst_w, std::sqrt(num / den));
    worst_alpha = std::max(worst_alpha, std::abs(f.alpha_u - d.alpha_u) / d.alpha_u);
  }
  std::printf("float vs double generated table (1000 headings): max rel W error %.3g, max rel alpha_u error %.3g\n",
              worst_w, worst_alpha);
  // float has 24 bits (6e-8); W = W̄⁻¹ amplifies by cond(W̄) ≈ 17 and interpolation adds a few ulps.
  return worst_w < 1e-5 && worst_alpha < 1e-5 ? 0 : 1;
}
