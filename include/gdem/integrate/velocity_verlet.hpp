// Velocity Verlet (kick-drift-kick): second order, symplectic for conservative forces.
#pragma once

#include <cstddef>

#include "gdem/concepts.hpp"
#include "gdem/core/particles.hpp"

namespace gdem::integrate {

/// Velocity Verlet, as LAMMPS's fix nve/sphere:
///
///   v += (dt/2) F/m;  r += v dt;  [forces at r(t+dt)];  v += (dt/2) F/m
///
/// and the same half kicks for w with the torque. Velocity-dependent (damping) forces see
/// the half-step velocity. Order 2; stable for dt < 2/omega (omega the highest contact
/// frequency). No per-disc storage beyond the particle state.
struct VelocityVerlet {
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
