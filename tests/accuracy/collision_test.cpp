// Two-disc head-on collisions: restitution coefficient and contact duration of the linear
// spring-dashpot law against their analytic values, for each integrator and several zeta.
#define BOOST_TEST_MODULE collision
#include <boost/test/unit_test.hpp>

#include <cmath>
#include <cstdio>

#include "gdem/catalogue.hpp"
#include "support.hpp"

using namespace gdem;
using test::Steppers;

namespace {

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
Analytic clamped_collision(double k, double m_ij, double zeta) {
  const double w0 = std::sqrt(k / m_ij), b = zeta * w0, w = w0 * std::sqrt(1.0 - zeta * zeta);
  if (zeta == 1.0) return {2.0 / w0, std::exp(-2.0)};
  const double tc = (pi - std::atan2(2.0 * b * w, w0 * w0 - 2.0 * b * b)) / w;
  return {tc, std::exp(-b * tc) * (b * std::sin(w * tc) - w * std::cos(w * tc)) / w};
}

struct Measured {
  double duration;
  double restitution;
};

template <class Step>
Measured collide(double zeta, double dt_factor, double kn) {
  using Sim = Simulation<contact::LinearFrictionless, Step, cell::Fixed, search::BruteForce>;
  const double v0 = 1.0, radius = 0.5;
  const Mat2 h = test::square(10.0);
  auto p = test::discs<false>(h, {{Vec2(4.0, 5.0), radius, Vec2(0.5 * v0, 0.0)},
                                  {Vec2(5.0 + 1e-6, 5.0), radius, Vec2(-0.5 * v0, 0.0)}});
  contact::LinearFrictionless::Params prm;
  prm.normal.kn = kn;
  prm.normal.zeta = zeta;
  const double dt = dt_factor * std::sqrt(p.mass[0] / kn);
  Sim sim(contact::LinearFrictionless(prm), cell::Fixed(h), search::BruteForce{}, std::move(p), dt);
  std::size_t in_contact = 0;
  bool touched = false;
  for (int n = 0; n < 1000000; ++n) {
    sim.step();
    const bool force = sim.particles().f[0].norm() > 0.0;
    in_contact += force;
    touched = touched || force;
    if (touched && !force) break;
  }
  const auto& v = sim.particles().v;
  return {double(in_contact) * dt, (v[1].x() - v[0].x()) / v0};  // approach speed was v0
}

constexpr double kn = 1e4;
constexpr double m_ij = pi / 8.0;  // two discs of radius 1/2, density 1
constexpr double zetas[] = {0.0, 0.1, 0.3, 0.5, 0.7, 0.9, 1.0};

// Tolerances at the study's time step (dt = 0.02 sqrt(m/kN), ~110 steps per contact):
// the duration is counted in whole steps (error < 1 step) and, for velocity Verlet and
// symplectic Euler, whose dashpot sees a velocity half a step old, shifted by up to about
// two more steps at strong damping (first order in dt). Restitution errors measured at
// this step: < 0.0045 for every scheme and zeta.
constexpr double restitution_tolerance = 0.005;
template <class Step>
constexpr double duration_tolerance_in_steps = 2.5;
template <>
constexpr double duration_tolerance_in_steps<integrate::Gear3> = 1.0;

}  // namespace

BOOST_AUTO_TEST_CASE_TEMPLATE(restitution_and_duration_match_the_linear_dashpot, Step, Steppers) {
  for (double zeta : zetas) {
    const auto exact = clamped_collision(kn, m_ij, zeta);
    const double dt = 0.02 * std::sqrt(2.0 * m_ij / kn);
    const auto got = collide<Step>(zeta, 0.02, kn);
    const double de = got.restitution - exact.restitution;
    const double dtc = got.duration - exact.duration;
    BOOST_TEST_MESSAGE("order " << Step::order << " zeta " << zeta << ": e " << got.restitution
                                << " (exact " << exact.restitution << ", error " << de
                                << "), duration " << got.duration << " (exact " << exact.duration
                                << ", error " << dtc / dt << " steps, " << dtc / exact.duration
                                << " relative)");
    BOOST_TEST(std::abs(de) <= restitution_tolerance, "zeta " << zeta);
    BOOST_TEST(std::abs(dtc) <= duration_tolerance_in_steps<Step> * dt, "zeta " << zeta);
    // Ten times smaller steps: the errors shrink at least tenfold (first order or better).
    const auto fine = collide<Step>(zeta, 0.002, kn);
    BOOST_TEST(std::abs(fine.restitution - exact.restitution) <= 0.1 * restitution_tolerance,
               "zeta " << zeta << " fine " << fine.restitution);
    BOOST_TEST(
        std::abs(fine.duration - exact.duration) <= 0.1 * duration_tolerance_in_steps<Step> * dt,
        "zeta " << zeta << " fine " << fine.duration);
  }
}
