// A contact law assembled from a normal slot and a tangential slot.
#pragma once

#include "gdem/concepts.hpp"
#include "gdem/core/contact_kinematics.hpp"

namespace gdem::contact {

/// Contact law = normal slot + tangential slot, evaluated in that order: the normal force
/// comes first and the tangential slot uses it (for the Coulomb cap).
///
/// Normal slot: `Params`, `template <class T> T force(kin) const`, `double stiffness() const`.
/// Tangential slot: `Params`, `template <class T> HistoryOf` (History = HistoryOf<double>),
/// `produces_torque`, a constructor `(Params, kn)`, `template <class T> T force(kin, fn,
/// HistoryOf<T>&) const`, `double mu() const`. T is double or simd::Doubles: written once
/// with simd::select / min / max instead of branches, a slot runs in the vectorised kernel.
/// A null tangential slot (NoTangential) has an empty History and no torque, so the scene
/// built on it carries neither tangential history nor angular state.
template <class Normal, class Tangential>
class Composite {
 public:
  template <class T>
  using HistoryOf = HistoryOfT<Tangential, T>;
  using History = HistoryOf<double>;
  static constexpr bool produces_torque = Tangential::produces_torque;

  struct Params {
    typename Normal::Params normal{};
    typename Tangential::Params tangential{};
  };

  Composite() : Composite(Params{}) {}
  explicit Composite(const Params& p)
      : normal_(p.normal), tangential_(p.tangential, normal_.stiffness()) {}

  /// One contact (T = double) or simd::width of them (T = simd::Doubles).
  /// Offered for the lane types both slots take: a slot written for doubles alone (a
  /// non-template force) keeps the law on the one-contact-at-a-time path.
  template <class T>
  requires requires(const Normal& n, const Tangential& t, const ContactKinematicsOf<T>& k,
                    const T& fn, HistoryOf<T>& h) {
    { n.force(k) } -> std::convertible_to<T>;
    { t.force(k, fn, h) } -> std::convertible_to<T>;
  }
  ContactForceOf<T> evaluate(const ContactKinematicsOf<T>& k, HistoryOf<T>& h) const {
    const T fn = normal_.force(k);
    return {fn, tangential_.force(k, fn, h)};
  }
  double friction_coefficient() const { return tangential_.mu(); }
  /// (the normal slot reads the overlap rate only)
  bool reads_slip_rate() const { return gdem::reads_slip_rate(tangential_); }
  double normal_stiffness() const { return normal_.stiffness(); }
  Params params() const { return {normal_.params(), tangential_.params()}; }

 private:
  Normal normal_;
  [[no_unique_address]] Tangential tangential_;
};

}  // namespace gdem::contact
