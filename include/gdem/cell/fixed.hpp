// A periodic cell that never changes: no affine field and no cell dynamics.
#pragma once

#include <stdexcept>

#include "gdem/concepts.hpp"
#include "gdem/core/types.hpp"

namespace gdem::cell {

/// Fixed periodic cell of matrix h (columns = cell vectors, det h > 0). Holds h and h^-1
/// only; `deforming = false` lets the driver drop every affine term at compile time.
class Fixed {
 public:
  static constexpr bool deforming = false;

  explicit Fixed(const Mat2& h) : h_(h), h_inv_(h.inverse()), area_(h.determinant()) {
    if (!(area_ > 0.0)) throw std::invalid_argument("cell: det h must be positive");
  }

  const Mat2& h() const { return h_; }
  const Mat2& h_inv() const { return h_inv_; }
  double area() const { return area_; }
  Mat2 velocity_gradient() const { return Mat2::Zero(); }
  int predict(double) { return 0; }
  void correct(const Mat2&, double) {}

 private:
  Mat2 h_;
  Mat2 h_inv_;
  double area_;
};

static_assert(PeriodicCell<Fixed>, "cell::Fixed must satisfy gdem::PeriodicCell");

}  // namespace gdem::cell
