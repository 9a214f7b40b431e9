// Velocity Verlet (kick-drift-kick): second order, symplectic for conservative forces.
#pragma once

#include "gdem/concepts.hpp"
#include "gdem/integrate/kick_drift.hpp"
#include "gdem/integrate/stability.hpp"

namespace gdem::integrate {

/// Velocity Verlet, as LAMMPS's fix nve/sphere:
///
///   v += (dt/2) F/m;  r += v dt;  [forces at r(t+dt)];  v += (dt/2) F/m
///
/// and the same half kicks for w with the torque. Velocity-dependent (damping) forces see
/// the half-step velocity. Order 2; stable for dt < 2/omega (omega the highest contact
/// frequency). No per-disc storage beyond the particle state.
struct VelocityVerlet : KickDriftPasses<VelocityVerlet> {
  /// Critical omega dt of the stiffest mode of a pre-compressed periodic chain against the
  /// contacts' damping ratio zeta (0, 0.1, ..., 0.9, 0.98, 1), measured by bisection
  /// (tests/accuracy/stability_test.cpp re-measures and checks them). The chain's mode has
  /// damping ratio z = sqrt(2) zeta, and the table follows the theory of Verlet with a damping
  /// force on the half-step velocity, omega dt < 2 (sqrt(1 + z^2) - z): 2 undamped.
  static constexpr double critical_omega_dt[] = {1.9995, 1.7367, 1.5130, 1.3245, 1.1664, 1.0360,
                                                 0.9265, 0.8351, 0.7579, 0.6922, 0.6465, 0.6361};
  static double stability_limit(double zeta_mode) {
    return interpolate_limit(critical_omega_dt, zeta_mode);
  }
  static constexpr int order = 2;
  static constexpr double close_kick = 0.5, open_kick = 0.5;
};

static_assert(Stepper<VelocityVerlet>, "VelocityVerlet must satisfy gdem::Stepper");

}  // namespace gdem::integrate
