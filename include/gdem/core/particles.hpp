// Particle state as structure-of-arrays; the angular fields exist only for rotating scenes.
#pragma once

#include <cstddef>
#include <stdexcept>
#include <type_traits>
#include <utility>
#include <vector>

#include "gdem/core/simd.hpp"
#include "gdem/core/types.hpp"

namespace gdem {

/// Discs from which a sample outgrows the caches of a core here (about 450 bytes a disc with
/// its list entries: 20 MB at N = 45369). The one threshold of the large-sample rules: the
/// spatial order's shorter rows (protocol::row_height) start there, and the automatic choice
/// of waves (Simulation::wave_levels) at twice it, where they pay with those rows
/// (Simulation::wave_min), for a team of two at four times (Simulation::team_wave_min).
inline constexpr std::size_t large_sample = 32768;

/// Angular state of the discs. Empty unless the contact law produces torques: a frictionless
/// scene carries no spin, no torque and no moment of inertia.
template <bool Rotating>
struct AngularState {
  void resize(std::size_t) {}
};

template <>
struct AngularState<true> {
  std::vector<double> omega;        ///< angular velocity (rad / time), counter-clockwise positive
  std::vector<double> torque;       ///< torque from contacts (force x length)
  std::vector<double> inv_inertia;  ///< 1 / (m R^2 / 2)
  void resize(std::size_t n) {
    omega.resize(n, 0.0);
    torque.resize(n, 0.0);
    inv_inertia.resize(n, 0.0);
  }
};

/// Discs of a 2D periodic assembly, structure-of-arrays.
///
/// Positions are reduced coordinates s (r = h s, h the cell matrix); they are wrapped into
/// [0,1)^2 whenever the neighbour list is rebuilt, not every step, so that the image shift
/// stored with each neighbour entry stays valid in between. Velocities are the fluctuating
/// part v~ = v - L r (L the cell's velocity gradient), in physical units.
/// Mass m = rho pi R^2 (unit thickness), moment of inertia m R^2 / 2.
template <bool Rotating>
struct Particles {
  static constexpr bool rotating = Rotating;

  std::vector<double> radius;
  std::vector<double> mass;
  std::vector<double> inv_mass;
  std::vector<Vec2> s;  ///< reduced position
  std::vector<Vec2> v;  ///< fluctuating velocity
  std::vector<Vec2> f;  ///< total contact force
  [[no_unique_address]] AngularState<Rotating> angular;

  std::size_t size() const { return radius.size(); }

  /// Appends a disc of radius `r` and density `rho` at reduced position `s0`, at rest.
  void add(const Vec2& s0, double r, double rho) {
    if (!(r > 0.0)) throw std::invalid_argument("disc radius must be positive");
    if (!(rho > 0.0)) throw std::invalid_argument("density must be positive");
    const double m = rho * pi * r * r;
    radius.push_back(r);
    mass.push_back(m);
    inv_mass.push_back(1.0 / m);
    s.push_back(s0);
    v.push_back(Vec2::Zero());
    f.push_back(Vec2::Zero());
    if constexpr (Rotating) {
      angular.omega.push_back(0.0);
      angular.torque.push_back(0.0);
      angular.inv_inertia.push_back(2.0 / (m * r * r));
    }
  }
};

/// The angular arrays' data pointers (rotating scenes; empty otherwise): see DiscArrays.
template <bool R>
struct AngularArrays {
  explicit AngularArrays(Particles<R>&) {}
};
template <>
struct AngularArrays<true> {
  explicit AngularArrays(Particles<true>& p)
      : omega(p.angular.omega.data()),
        torque(p.angular.torque.data()),
        inv_inertia(p.angular.inv_inertia.data()) {}
  double *omega, *torque, *inv_inertia;
};

/// The discs' arrays' data pointers for the steppers' loops, taken once per pass: read
/// through the vectors they would be re-read after every store (Eigen's stores, like the
/// intrinsics', may alias anything), which made a native step ~12 % slower.
template <bool R>
struct DiscArrays {
  explicit DiscArrays(Particles<R>& p)
      : s(p.s.data()),
        v(p.v.data()),
        f(p.f.data()),
        inv_mass(p.inv_mass.data()),
        angular(p),
        n(p.size()) {}
  Vec2 *s, *v, *f;
  const double* inv_mass;
  [[no_unique_address]] AngularArrays<R> angular;
  std::size_t n;
};

/// The no-op per-disc hook of the steppers' passes (see `gdem::Stepper`): takes a disc's index,
/// and whatever values a hook is offered with it.
struct NoDiscHook {
  template <class... Values>
  void operator()(std::size_t, const Values&...) const {}
};

/// Whether a predict hook keeps the step's increments that the group form shows it
/// (simd::Moved4's dr and dtheta), `H::keeps_increments`: a stepper that stores its increments
/// (gdem::StoresIncrements) then need not store them where it shows them so. The driver's
/// record pack keeps them in the kernel's records, from which alone the kernel then reads them.
template <class H>
concept KeepsIncrements = requires {
  requires std::remove_cvref_t<H>::keeps_increments;
};

/// The discs [begin, end) a stepper's pass covers: all of them unless the driver sweeps the
/// discs block by block (see `gdem::Stepper`). `end` is clamped to the number of discs.
struct DiscRange {
  std::size_t begin = 0, end = std::size_t(-1);
  std::size_t end_of(std::size_t n) const { return end < n ? end : n; }
};

/// The passes of the kick-drift steppers: one step's closing kick and the next step's kick
/// and drift, either or both in one pass over the discs:
///   Close:  before(i), then v += tau_close F/m,  w += tau_close T/I, corrected(i, v)
///   Open:   v += tau_open F/m,  w += tau_open T/I,  s += h^-1 dt v, then after(i)
/// (Verlet's correct is a closing half kick, its predict an opening one; symplectic Euler
/// closes with a whole kick and opens with a drift alone, tau_open = 0.) Both in one pass is
/// what the driver runs between two steps where it pays (gdem::FusesSteps, the steppers'
/// `fuses_steps`): each disc's arithmetic is that of the two passes, in the same order, so the
/// result is the same bit for bit. The step's displacement and rotation are dt v and dt w of
/// the velocities it leaves (the slip of the tangential springs: the contact kernel forms
/// them, nothing stores them). `before`, `corrected` and `after` are the driver's per-disc
/// work (corrected sees the velocity the step ends with, and after the disc's new values,
/// four discs at a time where they are in vectors: `corrected(i, group, v)` and
/// `after(i, group, moved)`, simd::Moved4); no closing barrier. Discs `r` only.
///
/// With AVX-512 the discs go four at a time (simd::Pairs4: the 2-vectors in one vector, the
/// spins in four lanes of another), `before` in a pass of its own; otherwise one pass, the
/// hooks fused, each disc's 2-vectors one SSE register. Measured on the A-0 packing (native
/// build, one CPU): frictional Verlet 1.046 with the vectors, the spins and `after` then each
/// in a loop of their own (2026-12-20), and 1.04 more with all in one loop, the records formed
/// from the registers (2026-12-21). Frictionless Verlet 0.945 with the vectors and `after` in
/// a loop of its own (the one fused pass kept then), 1.052 with the records from the registers.
template <bool Close, bool Open, bool R, class Before, class Corrected, class After>
[[gnu::always_inline]] inline void kicks(Particles<R>& p, double tau_close, double tau_open,
                                         double dt, const Mat2& h_inv, Before&& before,
                                         Corrected&& corrected, After&& after, DiscRange r) {
  [[maybe_unused]] const Mat2 m = h_inv * dt;
  const DiscArrays<R> d(p);
  const std::size_t first = r.begin, end = r.end_of(d.n);
  if constexpr (simd::transposes) {
    if constexpr (Close)
      for (std::size_t i = first; i < end; ++i) before(i);
    const simd::PairMatrix pm(m(0, 0), m(0, 1), m(1, 0), m(1, 1));
    double *const sd = d.s->data(), *const vd = d.v->data();
    const double* const fd = d.f->data();
    for (std::size_t i = first; i < end; i += 4) {
      const simd::Pairs4 g(end - i);
      const std::size_t k = 2 * i;
      const simd::Doubles fk = g.load(fd + k), im = g.spread(d.inv_mass + i);
      simd::Moved4 m{{}, g.load(vd + k), {}, {}, {}};
      if constexpr (Close) {
        m.v = simd::fma(tau_close * im, fk, m.v);
        corrected(i, g, std::as_const(m.v));
      }
      if constexpr (Open) m.v = simd::fma(tau_open * im, fk, m.v);
      g.store(vd + k, m.v);
      if constexpr (R) {
        const simd::Doubles tk = g.load_singles(d.angular.torque + i),
                            ii = g.load_singles(d.angular.inv_inertia + i);
        m.w = g.load_singles(d.angular.omega + i);
        if constexpr (Close) m.w = simd::fma(tau_close * ii, tk, m.w);
        if constexpr (Open) m.w = simd::fma(tau_open * ii, tk, m.w);
        g.store_singles(d.angular.omega + i, m.w);
      }
      if constexpr (Open) {
        m.s = g.load(sd + k) + pm * m.v;
        g.store(sd + k, m.s);
        after(i, g, std::as_const(m));
      }
    }
  } else {
    for (std::size_t i = first; i < end; ++i) {
      if constexpr (Close) before(i);
      Vec2 v = d.v[i];
      if constexpr (Close) {
        v = v + (tau_close * d.inv_mass[i]) * d.f[i];
        corrected(i, v);
      }
      if constexpr (Open) v = v + (tau_open * d.inv_mass[i]) * d.f[i];
      d.v[i] = v;
      if constexpr (Open) d.s[i] += m * v;
      if constexpr (R) {
        const auto& a = d.angular;
        double w = a.omega[i];
        if constexpr (Close) w = w + tau_close * a.inv_inertia[i] * a.torque[i];
        if constexpr (Open) w = w + tau_open * a.inv_inertia[i] * a.torque[i];
        a.omega[i] = w;
      }
      if constexpr (Open) after(i);
    }
  }
}

/// The opening kick and drift alone (tau = 0: a drift alone).
template <bool R, class After = NoDiscHook>
[[gnu::always_inline]] inline void kick_drift(Particles<R>& p, double tau, double dt,
                                              const Mat2& h_inv, After&& after = {},
                                              DiscRange r = {}) {
  kicks<false, true>(p, 0.0, tau, dt, h_inv, NoDiscHook{}, NoDiscHook{}, after, r);
}

/// The closing kick alone.
template <bool R, class Before = NoDiscHook>
[[gnu::always_inline]] inline void kick(Particles<R>& p, double tau, Before&& before = {},
                                        DiscRange r = {}) {
  kicks<true, false>(p, tau, 0.0, 0.0, Mat2::Identity(), before, NoDiscHook{}, NoDiscHook{}, r);
}

}  // namespace gdem
