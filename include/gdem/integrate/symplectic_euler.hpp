// Symplectic (semi-implicit) Euler: first order, the cheapest stepper.
#pragma once

#include "gdem/concepts.hpp"
#include "gdem/integrate/kick_drift.hpp"
#include "gdem/integrate/stability.hpp"

namespace gdem::integrate {

/// Symplectic Euler, position first:
///
///   r += v dt;  [forces at r(t+dt), damping with v(t)];  v += dt F/m
///
/// and w += dt T/I. Its positions obey the same recurrence as velocity Verlet's (the stored
/// velocity plays the part of Verlet's half-step velocity, and the dashpot sees the same
/// values); what differs is the start, v(0) instead of v(-dt/2), and the velocity it
/// reports, half a step behind. Hence order 1 globally on smooth problems started from
/// rest under load, and identical collisions when a contact starts from free flight.
/// Symplectic for conservative forces; stable for dt < 2/omega. No per-disc storage.
struct SymplecticEuler : KickDriftPasses<SymplecticEuler> {
  /// Critical omega dt of the stiffest mode of a pre-compressed periodic chain against the
  /// contacts' damping ratio zeta (0, 0.1, ..., 0.9, 0.98, 1), measured by bisection
  /// (tests/accuracy/stability_test.cpp re-measures and checks them); within 0.2 % of
  /// velocity Verlet's, 2 undamped.
  static constexpr double critical_omega_dt[] = {1.9995, 1.7367, 1.5130, 1.3235, 1.1664, 1.0350,
                                                 0.9255, 0.8341, 0.7570, 0.6913, 0.6465, 0.6361};
  static double stability_limit(double zeta_mode) {
    return interpolate_limit(critical_omega_dt, zeta_mode);
  }
  static constexpr int order = 1;
  static constexpr double close_kick = 1.0, open_kick = 0.0;  // (the drift alone)
};

static_assert(Stepper<SymplecticEuler>, "SymplecticEuler must satisfy gdem::Stepper");

}  // namespace gdem::integrate
