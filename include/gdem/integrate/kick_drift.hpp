// The passes of the kick-drift steppers (velocity Verlet, symplectic Euler), shared.
#pragma once

#include <cstddef>

#include "gdem/concepts.hpp"
#include "gdem/core/particles.hpp"
#include "gdem/core/simd.hpp"

namespace gdem::integrate {

/// A stepper whose correct is a kick of `S::close_kick` dt and whose predict is a kick of
/// `S::open_kick` dt and a drift (core/particles.hpp's `kicks`). S derives from it and adds
/// its order and stability limits. No per-disc storage beyond the particle state.
template <class S>
struct KickDriftPasses {
  static constexpr bool increments_are_dt_velocity = true;  ///< (kick_drift stores none)
  template <bool Rotating>
  struct Data {};

  template <bool R>
  static void initialise(Particles<R>&, Data<R>&, double) {}

  template <bool R, class After = NoDiscHook>
  [[gnu::always_inline]] static inline void predict(Particles<R>& p, Data<R>&, double dt,
                                                    const Mat2& h_inv, After&& after = {},
                                                    DiscRange r = {}) {
    kick_drift(p, S::open_kick * dt, dt, h_inv, after, r);
  }

  template <bool R, class Before = NoDiscHook>
  [[gnu::always_inline]] static inline void correct(Particles<R>& p, Data<R>&, double dt,
                                                    const Mat2&, Before&& before = {},
                                                    DiscRange r = {}) {
    kick(p, S::close_kick * dt, before, r);
  }

  /// Whether correct_predict pays (gdem::FusesSteps): in rotating scenes with AVX-512 (native
  /// frictional Verlet, A-0 packing, 2026-12-20: 1.07-1.08x the two passes). Not measured to
  /// pay elsewhere: frictionless with AVX-512 0.975 (2026-12-21); the portable build, where each
  /// pass has its hooks fused in, 0.94-1.0x with the hooks then taken by value.
  template <bool R>
  static constexpr bool fuses_steps = (simd::transposes && R);
  /// This step's correct and the next step's predict as one pass.
  template <bool R, class Before, class Corrected, class After>
  [[gnu::always_inline]] static inline void correct_predict(Particles<R>& p, Data<R>&, double dt,
                                                            const Mat2& h_inv, Before&& before,
                                                            Corrected&& corrected, After&& after,
                                                            DiscRange r = {}) {
    kicks<true, true>(p, S::close_kick * dt, S::open_kick * dt, dt, h_inv, before, corrected, after,
                      r);
  }
};

}  // namespace gdem::integrate
