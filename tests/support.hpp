// Helpers shared by gdem's tests: small hand-built scenes and random packings.
#pragma once

#include <cmath>
#include <random>
#include <vector>

#include <boost/mpl/list.hpp>

#include "gdem/catalogue.hpp"
#include "gdem/core/particles.hpp"

namespace gdem::test {

/// Every stepper, for tests over a type list (BOOST_AUTO_TEST_CASE_TEMPLATE).
using Steppers =
    boost::mpl::list<integrate::Gear3, integrate::VelocityVerlet, integrate::SymplecticEuler>;

struct Disc {
  Vec2 r;  ///< physical position
  double radius;
  Vec2 v = Vec2::Zero();
  double omega = 0.0;
};

/// Particles at physical positions in cell h (converted to reduced coordinates).
template <bool R>
Particles<R> discs(const Mat2& h, const std::vector<Disc>& list, double rho = 1.0) {
  Particles<R> p;
  const Mat2 hi = h.inverse();
  for (const auto& d : list) {
    p.add(hi * d.r, d.radius, rho);
    p.v.back() = d.v;
    if constexpr (R) p.angular.omega.back() = d.omega;
  }
  return p;
}

/// A square cell of side L.
inline Mat2 square(double l) {
  return l * Mat2::Identity();
}

/// A sheared cell: a1 = (L, 0), a2 = (gamma L, L).
inline Mat2 sheared(double l, double gamma) {
  Mat2 h;
  h << l, gamma * l, 0.0, l;
  return h;
}

/// n discs with radii uniform in [r_min, r_max] at uniformly random reduced positions of
/// cell h (overlaps allowed: a snapshot, not an equilibrium state).
template <bool R>
Particles<R> random_discs(std::size_t n, double r_min, double r_max, std::uint64_t seed,
                          double v_scale = 0.0, double rho = 1.0) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Particles<R> p;
  for (std::size_t k = 0; k < n; ++k) {
    p.add(Vec2(u(rng), u(rng)), r_min + (r_max - r_min) * u(rng), rho);
    p.v.back() = v_scale * Vec2(u(rng) - 0.5, u(rng) - 0.5);
    if constexpr (R) p.angular.omega.back() = v_scale * (u(rng) - 0.5);
  }
  return p;
}

/// A periodic chain of four discs of radius 1/2 along x, pre-compressed by an overlap
/// delta per contact, in a cell 4 high: disc i sits at ((i + 1/2) spacing, 2) + s_i u with
/// velocity s_i v and spin s_i w, s_i = +1, -1, +1, -1 (the chain's zone-boundary mode).
template <bool R>
struct Chain {
  Particles<R> particles;
  Mat2 h;
  double spacing;  ///< rest distance between neighbours, 1 - delta
};
template <bool R>
Chain<R> alternating_chain(double delta, const Vec2& u, const Vec2& v = Vec2::Zero(),
                           double w = 0.0) {
  const double spacing = 1.0 - delta;
  Mat2 h;
  h << 4.0 * spacing, 0.0, 0.0, 4.0;
  std::vector<Disc> chain;
  for (int i = 0; i < 4; ++i) {
    const double s = i % 2 ? -1.0 : 1.0;
    chain.push_back({Vec2(spacing * (i + 0.5), 2.0) + s * u, 0.5, s * v, s * w});
  }
  return {discs<R>(h, chain), h, spacing};
}

/// The clamped linear spring-dashpot collision (force max(0, k h + g hdot)), after
/// Schwager & Poeschel, Phys. Rev. E 75 (2007) 051304: the overlap follows
/// h = (v0/w) exp(-b t) sin(w t), b = zeta w0, w = w0 sqrt(1 - zeta^2), w0 = sqrt(k/m_ij),
/// and the force vanishes (the contact ends) when tan(w t) = -2 b w / (w0^2 - 2 b^2),
/// before the overlap does. At critical damping (zeta = 1) h = v0 t exp(-w0 t), and
/// k h + g hdot = m_ij w0 v0 exp(-w0 t) (2 - w0 t) vanishes at w0 t = 2: e = exp(-2).
struct Analytic {
  double duration;
  double restitution;
};
inline Analytic clamped_collision(double k, double m_ij, double zeta) {
  const double w0 = std::sqrt(k / m_ij), b = zeta * w0, w = w0 * std::sqrt(1.0 - zeta * zeta);
  if (zeta == 1.0) return {2.0 / w0, std::exp(-2.0)};
  const double tc = (pi - std::atan2(2.0 * b * w, w0 * w0 - 2.0 * b * b)) / w;
  return {tc, std::exp(-b * tc) * (b * std::sin(w * tc) - w * std::cos(w * tc)) / w};
}

/// Steps a head-on collision of discs 0 and 1 (approaching along x at relative speed
/// `approach`) until their first contact ends; returns the restitution coefficient.
template <class Sim>
double collide(Sim& sim, double approach, int max_steps = 100000) {
  bool touched = false;
  for (int n = 0; n < max_steps; ++n) {
    sim.step();
    const bool f = sim.particles().f[0].norm() > 0.0;
    if (touched && !f) break;
    touched = touched || f;
  }
  return (sim.particles().v[1].x() - sim.particles().v[0].x()) / approach;
}

/// The largest x in [lo, hi] (to within tol) with stable(x), by bisection, where stable(lo)
/// holds and stable(hi) does not.
template <class F>
double bisect_limit(double lo, double hi, F&& stable, double tol = 1e-3) {
  while (hi - lo > tol) {
    const double mid = 0.5 * (lo + hi);
    (stable(mid) ? lo : hi) = mid;
  }
  return lo;
}

/// Side of the square cell that holds the discs of `p` at void ratio e.
template <bool R>
double side_for_void_ratio(const Particles<R>& p, double e) {
  double a = 0.0;
  for (double r : p.radius) a += pi * r * r;
  return std::sqrt((1.0 + e) * a);
}

}  // namespace gdem::test
