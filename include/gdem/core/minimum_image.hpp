// The minimum image in a (possibly sheared) periodic cell, and when it is exact.
#pragma once

#include <cmath>
#include <sstream>
#include <stdexcept>

#include "gdem/core/types.hpp"

namespace gdem {

/// The integer image offset n that brings ds + n into [-1/2, 1/2] (one component). The
/// searches call it on wrapped positions, |ds| < 1, where two comparisons do; farther
/// separations take the general (slower, library) rounding.
inline double image_offset(double ds) {
  if (std::abs(ds) < 1.5) return double(ds < -0.5) - double(ds > 0.5);
  return -std::nearbyint(ds);
}

/// The integer image offset that brings the reduced separation ds into [-1/2, 1/2]^2.
inline Vec2 image_shift(const Vec2& ds) {
  return {image_offset(ds.x()), image_offset(ds.y())};
}

/// Wraps a reduced coordinate into [0, 1).
inline double wrap_unit(double x) {
  x -= std::floor(x);
  return x < 1.0 ? x : 0.0;
}

/// Widths of the cell across its two pairs of faces: w_x = A / |a2| (between the faces
/// s_x = 0 and s_x = 1), w_y = A / |a1|.
inline Vec2 cell_widths(const Mat2& h) {
  const double a = h.determinant();
  return {a / h.col(1).norm(), a / h.col(0).norm()};
}

/// Rounding the reduced separation gives the true nearest image of every pair closer than
/// `range` if and only if range < w/2 across both face pairs (|ds_k| <= |r| / w_k).
/// Throws, naming the numbers, when the cell is too small or too skewed for `range`.
inline void require_exact_minimum_image(const Mat2& h, double range) {
  const Vec2 w = cell_widths(h);
  if (!(range < 0.5 * w.minCoeff())) {
    std::ostringstream m;
    m << "periodic cell too small for its discs: interaction range " << range
      << " (largest diameter + skin) must be below half the cell width " << w.minCoeff()
      << "; use a larger cell (more discs) or a smaller skin";
    throw std::invalid_argument(m.str());
  }
}

}  // namespace gdem
