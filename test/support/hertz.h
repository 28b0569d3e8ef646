#pragma once
/// @file hertz.h
/// Test support: Hertz impact theory for the contact tests. The duration of a Hertz impact of
/// closing speed v and maximum compression δmax is 2 δmax / v · I with
/// I = ∫0^1 (1 − x^{5/2})^{−1/2} dx ≈ 1.4716 (the classical 2.94 δmax / v).

#include <cmath>

namespace dockhil::testsupport {

/// I = ∫0^1 (1 − x^{5/2})^{−1/2} dx, by x = 1 − u² (no end-point singularity) and Simpson's rule.
inline double hertzDurationIntegral() {
  auto f = [](double u) {
    if (u == 0.0) return 2.0 / std::sqrt(2.5);
    return 2.0 * u / std::sqrt(1.0 - std::pow(1.0 - u * u, 2.5));
  };
  const int n = 20000;
  double s = f(0.0) + f(1.0);
  for (int i = 1; i < n; ++i) s += (i % 2 ? 4.0 : 2.0) * f(static_cast<double>(i) / n);
  return s / (3.0 * n);
}

}  // namespace dockhil::testsupport
