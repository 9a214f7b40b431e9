// Damping a stress-controlled cell at a set fraction of the critical damping of its mode.
#pragma once

#include <algorithm>
#include <cmath>

#include "gdem/measure/affine_stiffness.hpp"

namespace gdem::prep {

/// Sets the cell's damping to nu = 2 zeta_c omega, omega the highest frequency of its
/// stress-controlled diagonal components: omega^2 = (A / h_aa^2) K_aa / M, with K the
/// affine stiffness of the current contact network. The cell mode is then damped at
/// zeta_c of critical whatever the packing, while a gas (no contacts) leaves the cell
/// free to fall in quickly. Contact damping alone damps this mode only weakly (a few
/// percent of critical in dense packings), so without it the cell rings. Call it every
/// few hundred steps: the network changes slowly.
template <class Sim>
void damp_cell(Sim& sim, double zeta_c) {
  auto& c = sim.cell();
  const Mat2 k = measure::affine_stiffness(sim);
  double w2 = 0.0;
  for (int a = 0; a < 2; ++a)
    if (c.control().is_stress(a, a))
      w2 = std::max(w2, c.area() / (c.h()(a, a) * c.h()(a, a)) * k(a, a) / c.control().mass);
  c.set_damping(2.0 * zeta_c * std::sqrt(w2));
}

}  // namespace gdem::prep
