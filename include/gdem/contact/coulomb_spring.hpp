// Tangential slot of a contact: incremental elastic spring capped by Coulomb friction.
#pragma once

#include <cmath>
#include <stdexcept>

#include "gdem/core/contact_kinematics.hpp"
#include "gdem/core/simd.hpp"

namespace gdem::contact {

/// Incremental tangential spring with a Coulomb cap (2D: one scalar along t).
///
///   u  += du                     (du the slip over the step at the contact point, rotations
///                                 included; v_t its rate)
///   fT  = kT u + gT v_t,  gT = 2 zeta_t sqrt(kT m_ij)     (zeta_t = 0 in the study)
///   if |fT| > mu fN:  fT = sign(fT) mu fN,  u = (fT - gT v_t) / kT   (sliding: the spring
///                                 holds what the cap leaves after the dashpot)
///
/// The spring u is the contact's history: it is born at 0 when the discs touch, lives with
/// the pair in the neighbour list and is erased when they separate. fT acts on disc i along
/// t; disc j gets the opposite. Evaluated after the normal force, whose value sets the cap.
///
/// Parameters: kt_over_kn (kT / kN), mu (>= 0), zeta_t (tangential damping ratio, >= 0).
class CoulombSpring {
 public:
  static constexpr bool produces_torque = true;
  struct Params {
    double kt_over_kn = 1.0;
    double mu = 0.5;
    double zeta_t = 0.0;
  };
  /// The spring, per contact (T = double) or per lane of a vector of contacts.
  template <class T>
  struct HistoryOf {
    T u{};  ///< elastic tangential displacement (length)
  };
  using History = HistoryOf<double>;

  CoulombSpring() = default;
  CoulombSpring(const Params& p, double kn)
      : p_(p),
        kt_(p.kt_over_kn * kn),
        two_zeta_sqrt_kt_(2.0 * p.zeta_t * std::sqrt(kt_)),
        inv_kt_(1.0 / kt_) {
    if (!(p.kt_over_kn > 0.0)) throw std::invalid_argument("contact: kt_over_kn must be positive");
    if (!(p.mu >= 0.0)) throw std::invalid_argument("contact: mu must be >= 0");
    if (!(p.zeta_t >= 0.0)) throw std::invalid_argument("contact: zeta_t must be >= 0");
  }

  /// Branch-free (min/max and selects): T = double or simd::Doubles, the same arithmetic.
  template <class T>
  T force(const ContactKinematicsOf<T>& k, const T& fn, HistoryOf<T>& h) const {
    const T u = h.u + k.slip;
    const T damper = two_zeta_sqrt_kt_ * k.sqrt_reduced_mass * k.slip_rate;
    const T trial = kt_ * u + damper;
    const T cap = p_.mu * fn;
    const T ft = simd::min(simd::max(trial, -cap), cap);
    h.u = simd::select(ft == trial, u, (ft - damper) * inv_kt_);
    return ft;
  }
  double mu() const { return p_.mu; }
  bool reads_slip_rate() const { return p_.zeta_t > 0.0; }  ///< (the dashpot's only input)
  double stiffness() const { return kt_; }
  const Params& params() const { return p_; }

 private:
  Params p_{};
  double kt_ = 1e4;
  double two_zeta_sqrt_kt_ = 0.0;
  double inv_kt_ = 1e-4;
};

}  // namespace gdem::contact
