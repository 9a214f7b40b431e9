// The named configurations that gdem's examples, protocols and tests use.
#pragma once

#include "gdem/cell/controlled.hpp"
#include "gdem/cell/fixed.hpp"
#include "gdem/contact/linear.hpp"
#include "gdem/integrate/gear3.hpp"
#include "gdem/integrate/symplectic_euler.hpp"
#include "gdem/integrate/velocity_verlet.hpp"
#include "gdem/search/brute_force.hpp"
#include "gdem/search/cell_list.hpp"
#include "gdem/search/verlet_list.hpp"
#include "gdem/simulation.hpp"

namespace gdem::catalogue {

/// The study's scheme (Gear order 3, Verlet list) with any law and cell.
template <class Law, class Cell>
using Study = Simulation<Law, integrate::Gear3, Cell, search::VerletList>;

/// Frictionless discs in a fixed cell: shaking (S1, S4) and gases.
using FrictionlessFixed = Study<contact::LinearFrictionless, cell::Fixed>;
/// Frictional discs in a fixed cell.
using FrictionalFixed = Study<contact::LinearFrictional, cell::Fixed>;
/// Frictionless discs in a stress-controlled cell: compression with mu = 0 (S2).
using FrictionlessControlled = Study<contact::LinearFrictionless, cell::Controlled>;
/// Frictional discs in a stress-controlled cell: compression with mu > 0 (S5), shear.
using FrictionalControlled = Study<contact::LinearFrictional, cell::Controlled>;

}  // namespace gdem::catalogue
