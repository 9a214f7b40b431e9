// Normal slot of a contact: linear spring-dashpot, never attractive.
#pragma once

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "gdem/core/contact_kinematics.hpp"
#include "gdem/core/simd.hpp"

namespace gdem::contact {

/// Linear spring-dashpot normal force.
///
///   fN = max(0, kN h + gN dh/dt),   gN = 2 zeta sqrt(kN m_ij)
///
/// h the overlap, m_ij the reduced mass, zeta the fraction of critical damping of the pair
/// oscillator (omega0 = sqrt(kN / m_ij)). Clamping at zero means the contact force ends
/// before the overlap does when zeta > 0: the analytic restitution coefficient and duration
/// of this clamped law are in tests/accuracy/collision_test.cpp (Schwager & Poeschel 2007).
///
/// Parameters: kn (force / length in 2D), zeta (dimensionless, 0 <= zeta <= 1; at critical
/// damping, zeta = 1, the force vanishes at omega0 t = 2 and the restitution is e^-2).
class LinearNormal {
 public:
  struct Params {
    double kn = 1e4;    ///< normal stiffness kN
    double zeta = 0.7;  ///< damping ratio
  };

  LinearNormal() = default;
  explicit LinearNormal(const Params& p)
      : p_(p), two_zeta_sqrt_kn_(2.0 * p.zeta * std::sqrt(p.kn)) {
    if (!(p.kn > 0.0)) throw std::invalid_argument("contact: kn must be positive");
    if (!(p.zeta >= 0.0 && p.zeta <= 1.0))
      throw std::invalid_argument("contact: zeta must lie in [0, 1]");
  }

  /// T = double for one contact, simd::Doubles for a vector of them (core/simd.hpp).
  template <class T>
  T force(const ContactKinematicsOf<T>& k) const {
    const T gn = two_zeta_sqrt_kn_ * k.sqrt_reduced_mass;
    return simd::max(p_.kn * k.overlap + gn * k.overlap_rate, T{});
  }
  double stiffness() const { return p_.kn; }
  const Params& params() const { return p_; }

 private:
  Params p_{};
  double two_zeta_sqrt_kn_ = 2.0 * 0.7 * 100.0;  // 2 zeta sqrt(kN) of the defaults
};

}  // namespace gdem::contact
