// The study's contact laws: linear spring-dashpot, with or without Coulomb friction.
#pragma once

#include "gdem/concepts.hpp"
#include "gdem/contact/composite.hpp"
#include "gdem/contact/coulomb_spring.hpp"
#include "gdem/contact/linear_normal.hpp"
#include "gdem/contact/no_tangential.hpp"

namespace gdem::contact {

/// Linear spring-dashpot normal force + incremental tangential spring capped by Coulomb.
/// Runtime parameters: kn, zeta (normal), kt_over_kn, mu, zeta_t (tangential).
using LinearFrictional = Composite<LinearNormal, CoulombSpring>;

/// The same normal law without tangential force: no history, no torque, no rotation.
using LinearFrictionless = Composite<LinearNormal, NoTangential>;

static_assert(ContactLaw<LinearFrictional>,
              "LinearFrictional must satisfy gdem::ContactLaw; see concepts.hpp for the table");
static_assert(ContactLaw<LinearFrictionless>,
              "LinearFrictionless must satisfy gdem::ContactLaw; see concepts.hpp for the table");

}  // namespace gdem::contact
