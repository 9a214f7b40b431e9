// Random velocities with zero total momentum and a set kinetic energy (shaking, S1/S4).
#pragma once

#include <cmath>
#include <random>

#include "gdem/core/particles.hpp"

namespace gdem::prep {

/// Draws Gaussian fluctuating velocities, removes the mass-weighted mean (zero momentum)
/// and rescales them so that the translational kinetic energy is `energy`. Spins are left
/// unchanged.
template <bool R, class Rng>
void random_velocities(Particles<R>& p, double energy, Rng& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  Vec2 momentum = Vec2::Zero();
  double mass = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    p.v[i] = Vec2(g(rng), g(rng)) * std::sqrt(p.inv_mass[i]);
    momentum += p.mass[i] * p.v[i];
    mass += p.mass[i];
  }
  double e = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    p.v[i] -= momentum / mass;
    e += 0.5 * p.mass[i] * p.v[i].squaredNorm();
  }
  if (e > 0.0)
    for (auto& v : p.v) v *= std::sqrt(energy / e);
}

}  // namespace gdem::prep
