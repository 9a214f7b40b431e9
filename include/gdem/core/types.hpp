// Vector and matrix types shared by every gdem family (2D, double precision).
#pragma once

#include <Eigen/Core>
#include <Eigen/LU>  // inverse() and determinant() of the 2x2 cell matrix

namespace gdem {

using Vec2 = Eigen::Vector2d;  ///< a 2D vector: position, velocity, force
using Mat2 = Eigen::Matrix2d;  ///< a 2x2 matrix: cell matrix h, stress, velocity gradient

/// The unit vector t = n rotated by +90 degrees: the tangential direction of a 2D contact.
inline Vec2 perp(const Vec2& n) {
  return {-n.y(), n.x()};
}

/// z-component of the 2D cross product a x b.
inline double cross(const Vec2& a, const Vec2& b) {
  return a.x() * b.y() - a.y() * b.x();
}

inline constexpr double pi = 3.14159265358979323846;

}  // namespace gdem
