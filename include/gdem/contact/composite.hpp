// A contact law assembled from a normal slot and a tangential slot.
#pragma once

#include "gdem/concepts.hpp"
#include "gdem/core/contact_kinematics.hpp"

namespace gdem::contact {

/// Contact law = normal slot + tangential slot, evaluated in that order: the normal force
/// comes first and the tangential slot uses it (for the Coulomb cap).
///
/// Normal slot: `Params`, `double force(kin) const`, `double stiffness() const`.
/// Tangential slot: `Params`, `History`, `produces_torque`, a constructor `(Params, kn)`,
/// `double force(kin, fn, History&) const`, `double mu() const`.
/// A null tangential slot (NoTangential) has an empty History and no torque, so the scene
/// built on it carries neither tangential history nor angular state.
template <class Normal, class Tangential>
class Composite {
 public:
  using History = typename Tangential::History;
  static constexpr bool produces_torque = Tangential::produces_torque;

  struct Params {
    typename Normal::Params normal{};
    typename Tangential::Params tangential{};
  };

  Composite() : Composite(Params{}) {}
  explicit Composite(const Params& p)
      : normal_(p.normal), tangential_(p.tangential, normal_.stiffness()) {}

  ContactForce evaluate(const ContactKinematics& k, History& h) const {
    const double fn = normal_.force(k);
    return {fn, tangential_.force(k, fn, h)};
  }
  double friction_coefficient() const { return tangential_.mu(); }
  double normal_stiffness() const { return normal_.stiffness(); }
  Params params() const { return {normal_.params(), tangential_.params()}; }

 private:
  Normal normal_;
  [[no_unique_address]] Tangential tangential_;
};

}  // namespace gdem::contact
