// Velocity Verlet (kick-drift-kick): second order, symplectic for conservative forces.
#pragma once

#include <cstddef>

#include "gdem/concepts.hpp"
#include "gdem/core/particles.hpp"
#include "gdem/integrate/stability.hpp"

namespace gdem::integrate {

/// Velocity Verlet, as LAMMPS's fix nve/sphere:
///
///   v += (dt/2) F/m;  r += v dt;  [forces at r(t+dt)];  v += (dt/2) F/m
///
/// and the same half kicks for w with the torque. Velocity-dependent (damping) forces see
/// the half-step velocity. Order 2; stable for dt < 2/omega (omega the highest contact
/// frequency). No per-disc storage beyond the particle state.
struct VelocityVerlet {
  /// Critical omega dt of the stiffest mode of a pre-compressed periodic chain against the
  /// contacts' damping ratio zeta (0, 0.1, ..., 0.9, 0.98), measured by bisection
  /// (tests/accuracy/stability_test.cpp re-measures and checks them). Undamped, the Verlet
  /// family's theoretical limit is 2.
  static constexpr double critical_omega_dt[] = {1.9995, 1.7986, 1.6491, 1.5492, 1.4911, 1.4140,
                                                 1.3235, 1.2416, 1.1664, 1.0979, 1.0464, 1.0350};
  static double stability_limit(double zeta_mode) {
    return interpolate_limit(critical_omega_dt, zeta_mode);
  }
  static constexpr int order = 2;
  template <bool Rotating>
  struct Data {};

  template <bool R>
  static void initialise(Particles<R>&, Data<R>&, double) {}

  template <bool R>
  static void predict(Particles<R>& p, Data<R>&, double dt, const Mat2& h_inv) {
    kick(p, 0.5 * dt);
    drift(p, dt, h_inv);
  }

  template <bool R>
  static void correct(Particles<R>& p, Data<R>&, double dt, const Mat2&) {
    kick(p, 0.5 * dt);
  }

 private:
  template <bool R>
  static void kick(Particles<R>& p, double tau) {
    for (std::size_t i = 0; i < p.size(); ++i) p.v[i] += (tau * p.inv_mass[i]) * p.f[i];
    if constexpr (R) {
      auto& a = p.angular;
      for (std::size_t i = 0; i < p.size(); ++i) a.omega[i] += tau * a.inv_inertia[i] * a.torque[i];
    }
  }
};

static_assert(Stepper<VelocityVerlet>, "VelocityVerlet must satisfy gdem::Stepper");

}  // namespace gdem::integrate
