// Tangential slot of a frictionless contact: the null policy.
#pragma once

#include "gdem/core/contact_kinematics.hpp"

namespace gdem::contact {

/// Tangential slot of a frictionless contact: no force, no history, no torque.
struct NoTangential {
  static constexpr bool produces_torque = false;
  struct Params {};
  struct History {};
  NoTangential() = default;
  NoTangential(const Params&, double) {}
  double force(const ContactKinematics&, double, History&) const { return 0.0; }
  double mu() const { return 0.0; }
  Params params() const { return {}; }
};

}  // namespace gdem::contact
