// Symplectic (semi-implicit) Euler: first order, the cheapest stepper.
#pragma once

#include <cstddef>

#include "gdem/concepts.hpp"
#include "gdem/core/particles.hpp"
#include "gdem/core/simd.hpp"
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
struct SymplecticEuler {
  /// Critical omega dt of the stiffest mode of a pre-compressed periodic chain against the
  /// contacts' damping ratio zeta (0, 0.1, ..., 0.9, 0.98, 1), measured by bisection
  /// (tests/accuracy/stability_test.cpp re-measures and checks them); within 0.2 % of
  /// velocity Verlet's, 2 undamped.
  static constexpr double critical_omega_dt[] = {1.9995, 1.7367, 1.5130, 1.3235, 1.1664, 1.0350,
                                                 0.9255, 0.8341, 0.7570, 0.6913, 0.6465, 0.6361};
  static double stability_limit(double zeta_mode) {
    return interpolate_limit(critical_omega_dt, zeta_mode);
  }
  static constexpr bool increments_are_dt_velocity = true;  ///< (kick_drift stores them)
  static constexpr int order = 1;
  template <bool Rotating>
  struct Data {};

  template <bool R>
  static void initialise(Particles<R>&, Data<R>&, double) {}

  template <bool R, class After = NoDiscHook>
  [[gnu::always_inline]] static inline void predict(Particles<R>& p, Data<R>&, double dt,
                                                    const Mat2& h_inv, After&& after = {},
                                                    DiscRange r = {}) {
    kick_drift(p, 0.0, dt, h_inv, after, r);  // (the drift alone)
  }

  template <bool R, class Before = NoDiscHook>
  [[gnu::always_inline]] static inline void correct(Particles<R>& p, Data<R>&, double dt,
                                                    const Mat2&, Before&& before = {},
                                                    DiscRange r = {}) {
    kick(p, dt, before, r);
  }

  /// Whether correct_predict pays (gdem::FusesSteps): as for velocity Verlet, whose passes
  /// these are (velocity_verlet.hpp).
  template <bool R>
  static constexpr bool fuses_steps = simd::transposes&& R;
  /// This step's correct and the next step's predict as one pass (a fixed cell's steps).
  template <bool R, class Before, class After>
  [[gnu::always_inline]] static inline void correct_predict(Particles<R>& p, Data<R>&, double dt,
                                                            const Mat2& h_inv, Before&& before,
                                                            After&& after, DiscRange r = {}) {
    kicks<true, true>(p, dt, 0.0, dt, h_inv, before, after, r);
  }
};

static_assert(Stepper<SymplecticEuler>, "SymplecticEuler must satisfy gdem::Stepper");

}  // namespace gdem::integrate
