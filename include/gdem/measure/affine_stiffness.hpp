// Affine (Voigt) estimate of the stiffness of a contact network against cell strains.
#pragma once

#include "gdem/core/types.hpp"

namespace gdem::measure {

/// K_ab = (1/A) sum_c kN |l_c|^2 n_a^2 n_b^2: the change of sigma_aa per unit strain
/// eps_bb if every contact followed the affine field (an upper bound: non-affine relaxation
/// only softens). It sets the frequency of a stress-controlled cell component,
/// omega^2 = (A / h_aa^2) K_aa / M for a diagonal component of a rectangular cell.
template <class Sim>
Mat2 affine_stiffness(const Sim& sim) {
  const double kn = sim.law().normal_stiffness();
  Mat2 k = Mat2::Zero();
  sim.for_each_contact([&](auto, auto, const Vec2& r, const Vec2&) {
    const double l2 = r.squaredNorm();
    const Vec2 n2 = r.cwiseProduct(r) / l2;  // n_a^2
    k += kn * l2 * n2 * n2.transpose();
  });
  return k / sim.cell().area();
}

}  // namespace gdem::measure
