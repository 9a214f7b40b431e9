// Void ratio e and solid fraction of a disc assembly.
#pragma once

#include <vector>

#include "gdem/core/types.hpp"

namespace gdem::measure {

/// Total disc area sum_i pi R_i^2 (2D, unit thickness).
inline double solid_area(const std::vector<double>& radius) {
  double a = 0.0;
  for (double r : radius) a += pi * r * r;
  return a;
}

/// e = A / sum_i pi R_i^2 - 1, A the cell area (overlaps are not subtracted).
inline double void_ratio(const std::vector<double>& radius, double cell_area) {
  return cell_area / solid_area(radius) - 1.0;
}

/// Mean diameter d = 2 <R>.
inline double mean_diameter(const std::vector<double>& radius) {
  double s = 0.0;
  for (double r : radius) s += r;
  return radius.empty() ? 0.0 : 2.0 * s / double(radius.size());
}

}  // namespace gdem::measure
