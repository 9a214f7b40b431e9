// Kinetic energy of the discs' fluctuating motion (translation and, if any, rotation).
#pragma once

#include <cstddef>
#include <vector>

#include "gdem/core/particles.hpp"

namespace gdem::measure {

/// E_k = sum_i (m_i |v~_i|^2 + I_i w_i^2) / 2, with v~ the fluctuating velocity.
template <bool R>
double kinetic_energy(const Particles<R>& p) {
  double e = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) e += 0.5 * p.mass[i] * p.v[i].squaredNorm();
  if constexpr (R)
    for (std::size_t i = 0; i < p.size(); ++i)
      e += 0.5 * p.angular.omega[i] * p.angular.omega[i] / p.angular.inv_inertia[i];
  return e;
}

/// Kinetic energy of the discs that touch something (`in_contact[i]` non-zero if disc i has
/// at least one contact), what an equilibrium test needs: a disc that touches nothing neither
/// loads the contact network nor is loaded by it. With no tangential damping its spin never
/// decays, and a rattler in flight across its cage is slowed only by its next, soft,
/// collision (in the trade sweep's 64-disc miniature one such disc held a compression for a
/// million steps after everything else had settled).
template <bool R>
double kinetic_energy_of_touching(const Particles<R>& p, const std::vector<char>& in_contact) {
  double e = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (!in_contact[i]) continue;
    e += 0.5 * p.mass[i] * p.v[i].squaredNorm();
    if constexpr (R) e += 0.5 * p.angular.omega[i] * p.angular.omega[i] / p.angular.inv_inertia[i];
  }
  return e;
}

/// Which discs have at least one force-carrying contact in `sim`'s last force evaluation.
template <class Sim>
std::vector<char> touching(const Sim& sim) {
  std::vector<char> t(sim.particles().size(), 0);
  sim.for_each_contact([&](auto i, auto j, const auto&, const auto&) { t[i] = t[j] = 1; });
  return t;
}

}  // namespace gdem::measure
