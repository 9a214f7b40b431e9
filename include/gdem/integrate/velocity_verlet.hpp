// Velocity Verlet (kick-drift-kick): second order, symplectic for conservative forces.
#pragma once

#include <cstddef>

#include "gdem/concepts.hpp"
#include "gdem/core/particles.hpp"
#include "gdem/core/simd.hpp"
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
  /// contacts' damping ratio zeta (0, 0.1, ..., 0.9, 0.98, 1), measured by bisection
  /// (tests/accuracy/stability_test.cpp re-measures and checks them). The chain's mode has
  /// damping ratio z = sqrt(2) zeta, and the table follows the theory of Verlet with a damping
  /// force on the half-step velocity, omega dt < 2 (sqrt(1 + z^2) - z): 2 undamped.
  static constexpr double critical_omega_dt[] = {1.9995, 1.7367, 1.5130, 1.3245, 1.1664, 1.0360,
                                                 0.9265, 0.8351, 0.7579, 0.6922, 0.6465, 0.6361};
  static double stability_limit(double zeta_mode) {
    return interpolate_limit(critical_omega_dt, zeta_mode);
  }
  static constexpr bool increments_are_dt_velocity = true;  ///< (kick_drift stores them)
  static constexpr int order = 2;
  template <bool Rotating>
  struct Data {};

  template <bool R>
  static void initialise(Particles<R>&, Data<R>&, double) {}

  template <bool R, class After = NoDiscHook>
  [[gnu::always_inline]] static inline void predict(Particles<R>& p, Data<R>&, double dt,
                                                    const Mat2& h_inv, After&& after = {},
                                                    DiscRange r = {}) {
    kick_drift(p, 0.5 * dt, dt, h_inv, after, r);
  }

  template <bool R, class Before = NoDiscHook>
  [[gnu::always_inline]] static inline void correct(Particles<R>& p, Data<R>&, double dt,
                                                    const Mat2&, Before&& before = {},
                                                    DiscRange r = {}) {
    kick(p, 0.5 * dt, before, r);
  }

  /// Whether correct_predict pays (gdem::FusesSteps): in rotating scenes with AVX-512 (native
  /// frictional Verlet, A-0 packing, 2026-12-20: 1.045-1.06x the two passes); not in the
  /// passes that fuse the hooks (native frictionless 0.94-0.98x; portable 0.96-1.0x).
  template <bool R>
  static constexpr bool fuses_steps = simd::transposes&& R;
  /// This step's correct and the next step's predict as one pass (a fixed cell's steps).
  template <bool R, class Before, class After>
  [[gnu::always_inline]] static inline void correct_predict(Particles<R>& p, Data<R>&, double dt,
                                                            const Mat2& h_inv, Before&& before,
                                                            After&& after, DiscRange r = {}) {
    kicks<true, true>(p, 0.5 * dt, 0.5 * dt, dt, h_inv, before, after, r);
  }
};

static_assert(Stepper<VelocityVerlet>, "VelocityVerlet must satisfy gdem::Stepper");

}  // namespace gdem::integrate
