// Initial state S0: polydisperse discs on a square lattice in a square periodic cell.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <stdexcept>

#include "gdem/core/particles.hpp"
#include "gdem/core/types.hpp"

namespace gdem::prep {

struct LatticeSpec {
  std::size_t nx = 32, ny = 32;  ///< lattice sites per direction (N = nx ny)
  double d_min = 0.25;           ///< diameters drawn uniformly in [d_min, d_max]
  double d_max = 0.5;
  double e0 = 1.0;  ///< target void ratio of the gas (raised if the lattice would overlap)
  double density = 1.0;
  std::uint64_t seed = 1;
};

template <bool R>
struct Sample {
  Particles<R> particles;
  Mat2 h;
};

/// Discs with diameters uniform in [d_min, d_max] on an nx x ny square lattice of spacing
/// a = max(d_max, sqrt((1 + e0) sum(pi R^2) / N)): the void ratio is e0 unless that would
/// make the largest discs overlap, in which case the spacing is d_max (e a little above e0).
template <bool R>
Sample<R> square_lattice(const LatticeSpec& spec) {
  if (spec.nx == 0 || spec.ny == 0) throw std::invalid_argument("lattice: empty lattice");
  if (!(spec.d_min > 0.0 && spec.d_max >= spec.d_min))
    throw std::invalid_argument("lattice: need 0 < d_min <= d_max");
  const std::size_t n = spec.nx * spec.ny;
  std::mt19937_64 rng(spec.seed);
  std::uniform_real_distribution<double> diameter(spec.d_min, spec.d_max);
  std::vector<double> radius(n);
  double solid = 0.0;
  for (auto& r : radius) {
    r = 0.5 * diameter(rng);
    solid += pi * r * r;
  }
  const double a = std::max(spec.d_max, std::sqrt((1.0 + spec.e0) * solid / double(n)));
  Sample<R> out;
  out.h = Mat2::Zero();
  out.h(0, 0) = a * double(spec.nx);
  out.h(1, 1) = a * double(spec.ny);
  for (std::size_t k = 0; k < n; ++k) {
    const double ix = double(k % spec.nx), iy = double(k / spec.nx);
    out.particles.add({(ix + 0.5) / double(spec.nx), (iy + 0.5) / double(spec.ny)}, radius[k],
                      spec.density);
  }
  return out;
}

}  // namespace gdem::prep
