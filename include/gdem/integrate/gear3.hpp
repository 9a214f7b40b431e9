// Gear predictor-corrector of order 3 (four values: r, v, a, jerk), the study's scheme.
#pragma once

#include <cstddef>
#include <type_traits>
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
  /// (tests/accuracy/stability_test.cpp re-measures and checks them). Undamped about sqrt(2),
  /// damped far below Verlet's: 0.27 at the study's zeta = 0.7 against Verlet's 0.84.
  static constexpr double critical_omega_dt[] = {1.4149, 0.9893, 0.7179, 0.5475, 0.4371, 0.3618,
                                                 0.3066, 0.2666, 0.2390, 0.2295, 0.2171, 0.2219};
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
    /// every predict before the kernel reads them: not part of a checkpoint.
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
  static void predict(Particles<R>& p, Data<R>& d, double dt, const Mat2& h_inv, After&& after = {},
                      DiscRange r = {}) {
    const double h2 = 0.5 * dt * dt, h3 = dt * dt * dt / 6.0;
    const DiscArrays<R> q(p);  // (the pointers taken once)
    Vec2* const s = q.s;
    Vec2* const v = q.v;
    Vec2* const a = d.a.data();
    const Vec2* const b = d.b.data();
    [[maybe_unused]] const auto& an = q.angular;
    [[maybe_unused]] Vec2* increment = nullptr;  // (rotating scenes: the kernel's dr)
    if constexpr (R) increment = d.angular.dr.data();
    const std::size_t first = r.begin, n = r.end_of(q.n);
    if constexpr (simd::transposes) {
      // four discs to a vector, here and in correct (native frictional Gear 1.06-1.11x its
      // build with Eigen's 2-vectors: docs/performance.md), the hook in a pass of its own
      const simd::PairMatrix l(h_inv(0, 0), h_inv(0, 1), h_inv(1, 0), h_inv(1, 1));
      double *const sd = s->data(), *const vd = v->data(), *const ad = a->data();
      const double* const bd = b->data();
      for (std::size_t i = first; i < n; i += 4) {
        const simd::Pairs4 g(n - i);
        const std::size_t k = 2 * i;
        const simd::Doubles vk = g.load(vd + k), ak = g.load(ad + k), bk = g.load(bd + k);
        const simd::Doubles dr = dt * vk + h2 * ak + h3 * bk;
        g.store(sd + k, g.load(sd + k) + l * dr);
        g.store(vd + k, vk + (dt * ak + h2 * bk));
        g.store(ad + k, ak + dt * bk);
        if constexpr (R) g.store(increment->data() + k, dr);
      }
      if constexpr (!R)
        for (std::size_t i = first; i < n; ++i) after(i);
    } else {
      for (std::size_t i = first; i < n; ++i) {
        const Vec2 dr = dt * v[i] + h2 * a[i] + h3 * b[i];
        s[i] += h_inv * dr;
        v[i] += dt * a[i] + h2 * b[i];
        a[i] += dt * b[i];
        if constexpr (R)
          increment[i] = dr;
        else
          after(i);
      }
    }
    if constexpr (R) {
      double* const alpha = d.angular.alpha.data();
      const double* const beta = d.angular.beta.data();
      double* const dtheta = d.angular.dtheta.data();
      for (std::size_t i = first; i < n; ++i) {
        // The rotation over the step, from the same Taylor series as the displacement.
        dtheta[i] = dt * an.omega[i] + h2 * alpha[i] + h3 * beta[i];
        an.omega[i] += dt * alpha[i] + h2 * beta[i];
        alpha[i] += dt * beta[i];
      }
      // the hook in a pass of its own, as in correct: the loops above then vectorise (fused
      // into the angular loop it cost ~2-4 % of a Gear step, same-run A/B, native build)
      for (std::size_t i = first; i < n; ++i) after(i);
    }
  }

  template <bool R, class Before = NoDiscHook>
  static void correct(Particles<R>& p, Data<R>& d, double dt, const Mat2& h_inv,
                      Before&& before = {}, DiscRange r = {}) {
    // With D = (F/m - a_pred) dt^2/2, unscaled: r += c0 D, v += (c1 / dt) D, a += (2 c2 / dt^2) D,
    // b += (6 c3 / dt^3) D.
    const double kr = c0 * 0.5 * dt * dt, kv = c1 * 0.5 * dt, kb = 3.0 * c3 / dt;
    const Mat2 mr = kr * h_inv;
    // the hook in a pass of its own: fused into the corrector's loop it cost ~10 % of a Gear
    // step (same-run A/B, native build)
    const DiscArrays<R> q(p);  // (the pointers taken once)
    const std::size_t first = r.begin, n = r.end_of(q.n);
    for (std::size_t i = first; i < n; ++i) before(i);
    Vec2* const s = q.s;
    Vec2* const v = q.v;
    const Vec2* const f = q.f;
    const double* const inv_mass = q.inv_mass;
    Vec2* const a = d.a.data();
    Vec2* const b = d.b.data();
    if constexpr (simd::transposes) {  // (four discs to a vector, as in predict)
      const simd::PairMatrix m(mr(0, 0), mr(0, 1), mr(1, 0), mr(1, 1));
      double *const sd = s->data(), *const vd = v->data(), *const ad = a->data();
      double* const bd = b->data();
      const double* const fd = f->data();
      for (std::size_t i = first; i < n; i += 4) {
        const simd::Pairs4 g(n - i);
        const std::size_t k = 2 * i;
        const simd::Doubles ak = g.load(ad + k);
        const simd::Doubles da = g.spread(inv_mass + i) * g.load(fd + k) - ak;
        g.store(sd + k, g.load(sd + k) + m * da);
        g.store(vd + k, g.load(vd + k) + kv * da);
        g.store(ad + k, ak + c2 * da);
        g.store(bd + k, g.load(bd + k) + kb * da);
      }
    } else {
      for (std::size_t i = first; i < n; ++i) {
        const Vec2 da = inv_mass[i] * f[i] - a[i];
        s[i] += mr * da;
        v[i] += kv * da;
        a[i] += c2 * da;
        b[i] += kb * da;
      }
    }
    if constexpr (R) {
      const auto& an = q.angular;
      double* const alpha = d.angular.alpha.data();
      double* const beta = d.angular.beta.data();
      for (std::size_t i = first; i < n; ++i) {
        const double da = an.inv_inertia[i] * an.torque[i] - alpha[i];
        an.omega[i] += kv * da;
        alpha[i] += c2 * da;
        beta[i] += kb * da;
      }
    }
  }
};

static_assert(Stepper<Gear3>, "Gear3 must satisfy gdem::Stepper");

}  // namespace gdem::integrate
