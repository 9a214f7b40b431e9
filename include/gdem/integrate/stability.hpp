// Stability limits of the steppers: interpolating a measured table against the damping ratio.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <iterator>

namespace gdem::integrate {

/// The damping ratios at which each stepper's critical omega dt is tabulated.
inline constexpr double stability_zetas[] = {0.0, 0.1, 0.2, 0.3, 0.4,  0.5,
                                             0.6, 0.7, 0.8, 0.9, 0.98, 1.0};

/// Linear interpolation of a table over `stability_zetas` (0 to critical damping, 1).
template <std::size_t N>
double interpolate_limit(const double (&table)[N], double zeta) {
  static_assert(N == std::size(stability_zetas), "one critical value per tabulated zeta");
  if (!(zeta > 0.0)) return table[0];
  for (std::size_t k = 1; k < N; ++k)
    if (zeta <= stability_zetas[k]) {
      const double w =
          (zeta - stability_zetas[k - 1]) / (stability_zetas[k] - stability_zetas[k - 1]);
      return (1.0 - w) * table[k - 1] + w * table[k];
    }
  return table[N - 1];
}

/// The largest dt factor f (dt = f sqrt(m_min / kN)) a stepper tolerates in a dense packing
/// of contacts with damping ratio zeta. The tables are measured on a chain's stiffest mode,
/// omega = 2 sqrt(kN / m); in a 2D packing a disc of the smallest mass with up to six
/// contacts whose neighbours move against it bounds the stiffest mode by
/// omega_max^2 = 6 kN / m_min, so f < limit(zeta) / sqrt(6). Damped contacts between unequal
/// masses damp a packing's modes unevenly, which lowers the limit below the chain's: measured
/// on a jammed polydisperse packing (tests/accuracy/stability_test.cpp) the critical f is
/// 1.03 to 1.18 times limit(zeta) / sqrt(6) (zeta 0, 0.7 and 1; the lowest for Gear at 0.7
/// and 1, 1.04 and 1.03; 2026-12-25, since Gear's table was corrected from zeta = 0.8 on), so
/// the bound keeps a factor `packing_margin` below it.
inline constexpr double packing_margin = 0.8;

template <class Step>
double max_dt_factor(double zeta) {
  return packing_margin * Step::stability_limit(zeta) / std::sqrt(6.0);
}

}  // namespace gdem::integrate
