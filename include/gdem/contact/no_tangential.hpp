// Tangential slot of a frictionless contact: the null policy.
#pragma once

#include "gdem/core/contact_kinematics.hpp"

namespace gdem::contact {

/// Tangential slot of a frictionless contact: no force, no history, no torque.
struct NoTangential {
  static constexpr bool produces_torque = false;
  struct Params {};
  template <class T>
  struct HistoryOf {};
  using History = HistoryOf<double>;
  NoTangential() = default;
  NoTangential(const Params&, double) {}
  template <class T>
  T force(const ContactKinematicsOf<T>&, const T&, HistoryOf<T>&) const {
    return T{};
  }
  double mu() const { return 0.0; }
  bool reads_slip_rate() const { return false; }
  Params params() const { return {}; }
};

}  // namespace gdem::contact
