// Scalar measures of a 2D stress tensor (compression positive): pressure, shear, ratios.
#pragma once

#include <cmath>

#include "gdem/core/types.hpp"

namespace gdem::measure {

/// Mean stress p = (sigma_xx + sigma_yy) / 2.
inline double pressure(const Mat2& s) {
  return 0.5 * (s(0, 0) + s(1, 1));
}

/// Deviatoric stress q = sqrt(((sigma_xx - sigma_yy) / 2)^2 + sigma_xy^2) (symmetric part),
/// the radius of Mohr's circle.
inline double deviator(const Mat2& s) {
  const double d = 0.5 * (s(0, 0) - s(1, 1)), x = 0.5 * (s(0, 1) + s(1, 0));
  return std::sqrt(d * d + x * x);
}

/// Shear stress of a simple shear with h_xy increasing, tau = -(sigma_xy + sigma_yx) / 2:
/// positive when the sample resists the imposed shear (with compression positive, the
/// contacts along the compressive direction (1, -1) give sigma_xy < 0).
inline double simple_shear_stress(const Mat2& s) {
  return -0.5 * (s(0, 1) + s(1, 0));
}

}  // namespace gdem::measure
