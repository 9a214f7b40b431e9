// Gear predictor-corrector of order 3 (four values: r, v, a, jerk), the study's scheme.
#pragma once

#include <cstddef>
#include <type_traits>
#include <utility>
#include <vector>

#include "gdem/concepts.hpp"
#include "gdem/core/particles.hpp"
#include "gdem/core/simd.hpp"
#include "gdem/integrate/stability.hpp"

namespace gdem::integrate {

/// Gear predictor-corrector for a second-order equation, four values (Allen & Tildesley,
/// "Computer simulation of liquids", sec. 3.2): r, r1 = v dt, r2 = a dt^2/2, r3 = b dt^3/6.
///
///   predict:  Taylor (Pascal triangle) r, v, a, b from t to t + dt
///   [forces at the predicted r, v]
///   correct:  D = (F/m - a_pred) dt^2/2;  r += c0 D, r1 += c1 D, r2 += c2 D, r3 += c3 D
///   with c0 = 1/6, c1 = 5/6, c2 = 1, c3 = 1/3.
///
/// Rotation uses the same scheme on the angle, whose value is never needed for discs, so
/// only w, dw/dt and d2w/dt2 are kept. Per-disc storage: a and b (and, when the scene
/// rotates, the angular pair and the step's increments dr, dtheta for the springs). Global
/// order 3 on smooth problems (measured in tests/accuracy/convergence_test.cpp). Initialised
/// with a = F/m and b from the driver's estimate of the jerk (`wants_jerk`): with b = 0 the
/// start alone would make it second order.
struct Gear3 {
  /// Critical omega dt of the stiffest mode of a pre-compressed periodic chain against the
  /// contacts' damping ratio zeta (0, 0.1, ..., 0.9, 0.98, 1), measured by bisection
  /// (tests/accuracy/stability_test.cpp re-measures them, and checks them against the linear
  /// stability of Gear's map on a damped oscillator). Undamped sqrt(2), damped far below
  /// Verlet's: 0.27 at the study's zeta = 0.7 against Verlet's 0.84, 0.19 at zeta = 1.
  /// (Until 2026-12-25 the entries from zeta = 0.8 on read 0.2390, 0.2295, 0.2171, 0.2219,
  /// 1-17 % above the linear limit: measured with a mode so large that the dashpot's clamp at
  /// fN = 0 held its growth.)
  static constexpr double critical_omega_dt[] = {1.4149, 0.9893, 0.7179, 0.5475, 0.4371, 0.3618,
                                                 0.3066, 0.2666, 0.2352, 0.2104, 0.1933, 0.1895};
  static double stability_limit(double zeta_mode) {
    return interpolate_limit(critical_omega_dt, zeta_mode);
  }
  static constexpr int order = 3;
  static constexpr bool wants_jerk = true;
  static constexpr double c0 = 1.0 / 6.0, c1 = 5.0 / 6.0, c2 = 1.0, c3 = 1.0 / 3.0;

  struct NoAngular {};
  struct Angular {
    std::vector<double> alpha, beta;  ///< angular acceleration and its time derivative
    /// The step's displacement and rotation as predict made them (Taylor series in dt, not
    /// dt v and dt w): the contact kernel integrates the springs' slip from them. Written by
    /// every predict before the kernel reads them (not part of a checkpoint), except where
    /// predict shows them to a hook that keeps them (gdem::KeepsIncrements: the driver's
    /// records, with AVX-512; Gear 1.06x, 2026-12-21).
    std::vector<Vec2> dr;
    std::vector<double> dtheta;
  };
  template <bool Rotating>
  struct Data {
    std::vector<Vec2> a, b;  ///< acceleration and its time derivative
    [[no_unique_address]] std::conditional_t<Rotating, Angular, NoAngular> angular;

    /// The derivatives a checkpoint must keep (io/archive.hpp).
    template <class Ar>
    void visit_state(Ar& ar) {
      ar("a", a);
      ar("b", b);
      if constexpr (Rotating) {
        ar("alpha", angular.alpha);
        ar("beta", angular.beta);
        if constexpr (Ar::loading) {
          angular.dr.assign(angular.alpha.size(), Vec2::Zero());
          angular.dtheta.assign(angular.alpha.size(), 0.0);
        }
      }
    }
  };

  template <bool R>
  static void initialise(Particles<R>& p, Data<R>& d, double) {
    const std::size_t n = p.size();
    d.a.resize(n);
    d.b.assign(n, Vec2::Zero());
    for (std::size_t i = 0; i < n; ++i) d.a[i] = p.inv_mass[i] * p.f[i];
    if constexpr (R) {
      d.angular.alpha.resize(n);
      d.angular.beta.assign(n, 0.0);
      d.angular.dr.assign(n, Vec2::Zero());
      d.angular.dtheta.assign(n, 0.0);
      for (std::size_t i = 0; i < n; ++i)
        d.angular.alpha[i] = p.angular.inv_inertia[i] * p.angular.torque[i];
    }
  }

  /// Sets the time derivatives of the accelerations (linear and angular) at the start.
  template <bool R>
  static void set_jerk(Data<R>& d, const std::vector<Vec2>& jerk,
                       const std::vector<double>& angular) {
    d.b = jerk;
    if constexpr (R) d.angular.beta = angular;
  }

  template <bool R, class After = NoDiscHook>
  [[gnu::always_inline]] static inline void predict(Particles<R>& p, Data<R>& d, double dt,
                                                    const Mat2& h_inv, After&& after = {},
                                                    DiscRange r = {}) {
    pass<false, true>(p, d, dt, h_inv, NoDiscHook{}, NoDiscHook{}, after, r);
  }

  template <bool R, class Before = NoDiscHook>
  [[gnu::always_inline]] static inline void correct(Particles<R>& p, Data<R>& d, double dt,
                                                    const Mat2& h_inv, Before&& before = {},
                                                    DiscRange r = {}) {
    pass<true, false>(p, d, dt, h_inv, before, NoDiscHook{}, NoDiscHook{}, r);
  }

  /// Whether correct_predict pays (gdem::FusesSteps): with AVX-512 (native Gear, A-0 packing,
  /// 2026-12-20: frictional 0.99-1.06x the two passes, frictionless 1.01-1.05x); not with
  /// Eigen's 2-vectors (portable: 0.96x, 0.97x).
  template <bool R>
  static constexpr bool fuses_steps = simd::transposes;
  /// This step's correct and the next step's predict as one pass.
  template <bool R, class Before, class Corrected, class After>
  [[gnu::always_inline]] static inline void correct_predict(Particles<R>& p, Data<R>& d, double dt,
                                                            const Mat2& h_inv, Before&& before,
                                                            Corrected&& corrected, After&& after,
                                                            DiscRange r = {}) {
    pass<true, true>(p, d, dt, h_inv, before, corrected, after, r);
  }

 private:
  /// The corrector (Correct: `before(i)` first, then each disc's D = (F/m - a_pred) dt^2/2
  /// applied to its four values, the corrected velocity shown to `corrected`), the predictor
  /// (Predict: each disc's Taylor step, then `after`), or both, the corrector first: each disc's
  /// arithmetic is that of the two passes in turn, so the result is the same bit for bit. With
  /// AVX-512 the values go four discs at a time (simd::Pairs4: the 2-vectors in one vector, the
  /// angular values in four lanes of another; native frictional Gear 1.06-1.11x its build with
  /// Eigen's 2-vectors, docs/performance.md), and `after` is shown the group's new values in
  /// registers (simd::Moved4), from which the driver forms the kernel's records without reading
  /// them back (1.05-1.08x the angular values and `after` in loops of their own, 2026-12-21).
  /// `before` runs as a pass of its own (fused into the corrector's loop it cost ~10 %
  /// of a Gear step). Without AVX-512 the angular values have a loop of their own, and `after`
  /// follows it in rotating scenes.
  template <bool Correct, bool Predict, bool R, class Before, class Corrected, class After>
  [[gnu::always_inline]] static inline void pass(Particles<R>& p, Data<R>& d, double dt,
                                                 const Mat2& h_inv, Before&& before,
                                                 Corrected&& corrected, After&& after,
                                                 DiscRange r) {
    // With D unscaled: r += c0 D, v += (c1 / dt) D, a += (2 c2 / dt^2) D, b += (6 c3 / dt^3) D.
    const double kr = c0 * 0.5 * dt * dt, kv = c1 * 0.5 * dt, kb = 3.0 * c3 / dt;
    const double h2 = 0.5 * dt * dt, h3 = dt * dt * dt / 6.0;
    const Mat2 mr = kr * h_inv;
    // One disc's (or one group's) values: the corrector's D from the acceleration F/m (the
    // corrected velocity shown to `seen`), then the predictor's step and its increment dr.
    const auto advance = [&]<class X, class M>(X& s, X& v, X& a, X& b, const X& accel, const M& ms,
                                               const M& l, X& dr, auto&& seen) {
      if constexpr (Correct) {
        const X da = accel - a;
        s = s + ms * da;
        v = v + kv * da;
        a = a + c2 * da;
        b = b + kb * da;
        seen(std::as_const(v));
      }
      if constexpr (Predict) {
        dr = dt * v + h2 * a + h3 * b;
        s = s + l * dr;
        v = v + (dt * a + h2 * b);
        a = a + dt * b;
      }
    };
    // The same for the angular values (the angle itself not kept): its increment dtheta is
    // the rotation over the step, from the same Taylor series as the displacement.
    const auto turn = [&]<class X>(X& w, X& al, X& be, const X& accel, X& dtheta) {
      if constexpr (Correct) {
        const X da = accel - al;
        w = w + kv * da;
        al = al + c2 * da;
        be = be + kb * da;
      }
      if constexpr (Predict) {
        dtheta = dt * w + h2 * al + h3 * be;
        w = w + (dt * al + h2 * be);
        al = al + dt * be;
      }
    };
    const DiscArrays<R> q(p);  // (the pointers taken once)
    const std::size_t first = r.begin, n = r.end_of(q.n);
    if constexpr (Correct)
      for (std::size_t i = first; i < n; ++i) before(i);
    Vec2* const s = q.s;
    Vec2* const v = q.v;
    const Vec2* const f = q.f;
    const double* const inv_mass = q.inv_mass;
    Vec2* const a = d.a.data();
    Vec2* const b = d.b.data();
    [[maybe_unused]] Vec2* increment = nullptr;  // (rotating scenes: the kernel's dr)
    [[maybe_unused]] double *alpha = nullptr, *beta = nullptr, *dtheta = nullptr;
    if constexpr (R) {
      alpha = d.angular.alpha.data();
      beta = d.angular.beta.data();
      dtheta = d.angular.dtheta.data();
      if constexpr (Predict) increment = d.angular.dr.data();
    }
    if constexpr (simd::transposes) {
      const simd::PairMatrix ms(mr(0, 0), mr(0, 1), mr(1, 0), mr(1, 1));
      const simd::PairMatrix l(h_inv(0, 0), h_inv(0, 1), h_inv(1, 0), h_inv(1, 1));
      double *const sd = s->data(), *const vd = v->data(), *const ad = a->data();
      double* const bd = b->data();
      const double* const fd = f->data();
      for (std::size_t i = first; i < n; i += 4) {
        const simd::Pairs4 g(n - i);
        const std::size_t k = 2 * i;
        simd::Moved4 m{g.load(sd + k), g.load(vd + k), {}, {}, {}};
        simd::Doubles ak = g.load(ad + k), bk = g.load(bd + k), accel;
        if constexpr (Correct) accel = g.spread(inv_mass + i) * g.load(fd + k);
        advance(m.s, m.v, ak, bk, accel, ms, l, m.dr,
                [&](const simd::Doubles& u) { corrected(i, g, u); });
        g.store(sd + k, m.s);
        g.store(vd + k, m.v);
        g.store(ad + k, ak);
        if constexpr (Correct) g.store(bd + k, bk);
        if constexpr (R) {
          const auto& an = q.angular;
          simd::Doubles al = g.load_singles(alpha + i), be = g.load_singles(beta + i), torque;
          m.w = g.load_singles(an.omega + i);
          if constexpr (Correct)
            torque = g.load_singles(an.inv_inertia + i) * g.load_singles(an.torque + i);
          turn(m.w, al, be, torque, m.dtheta);
          g.store_singles(an.omega + i, m.w);
          g.store_singles(alpha + i, al);
          if constexpr (Correct) g.store_singles(beta + i, be);
          if constexpr (Predict && !KeepsIncrements<After>) {
            g.store(increment->data() + k, m.dr);
            g.store_singles(dtheta + i, m.dtheta);
          }
        }
        if constexpr (Predict) after(i, g, std::as_const(m));
      }
    } else {
      for (std::size_t i = first; i < n; ++i) {
        Vec2 accel = Vec2::Zero(), dr;
        if constexpr (Correct) accel = inv_mass[i] * f[i];
        advance(s[i], v[i], a[i], b[i], accel, mr, h_inv, dr,
                [&](const Vec2& u) { corrected(i, u); });
        if constexpr (R && Predict) increment[i] = dr;
        if constexpr (Predict && !R) after(i);
      }
      if constexpr (R) {
        const auto& an = q.angular;
        for (std::size_t i = first; i < n; ++i) {
          double w = an.omega[i], al = alpha[i], be = beta[i], torque = 0.0, rotation;
          if constexpr (Correct) torque = an.inv_inertia[i] * an.torque[i];
          turn(w, al, be, torque, rotation);
          an.omega[i] = w;
          alpha[i] = al;
          if constexpr (Correct) beta[i] = be;
          if constexpr (Predict) dtheta[i] = rotation;
        }
        if constexpr (Predict)
          for (std::size_t i = first; i < n; ++i) after(i);
      }
    }
  }
};

static_assert(Stepper<Gear3>, "Gear3 must satisfy gdem::Stepper");

}  // namespace gdem::integrate
