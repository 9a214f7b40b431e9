// Stress carried by each disc: each contact's virial split half and half between its discs.
#pragma once

#include <cstddef>
#include <vector>

#include "gdem/core/types.hpp"

namespace gdem::measure {

/// sigma_i = (1 / (pi R_i^2)) sum over the contacts c of i of -(1/2) f_c (x) l_c, compression
/// positive (f_c the force on the contact's first disc, l_c the branch vector from it to
/// the second), so that sum_i pi R_i^2 sigma_i is the contact part of the sample's stress
/// times its area (Simulation::contact_stress).
template <class Sim>
std::vector<Mat2> disc_stress(const Sim& sim) {
  const auto& p = sim.particles();
  std::vector<Mat2> sigma(p.size(), Mat2::Zero());
  sim.for_each_contact([&](std::size_t i, std::size_t j, const Vec2& r, const Vec2& fi) {
    const Mat2 half = -0.5 * fi * r.transpose();
    sigma[i] += half;
    sigma[j] += half;
  });
  for (std::size_t i = 0; i < p.size(); ++i) sigma[i] /= pi * p.radius[i] * p.radius[i];
  return sigma;
}

}  // namespace gdem::measure
