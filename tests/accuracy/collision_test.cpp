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
    const auto exact = test::clamped_collision(kn, m_ij, zeta);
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
    // Ten times smaller steps: the errors fall within a tenth of the tolerances above (as
    // first order or better would make errors as large as those tolerances).
    const auto fine = collide<Step>(zeta, 0.002, kn);
    BOOST_TEST(std::abs(fine.restitution - exact.restitution) <= 0.1 * restitution_tolerance,
               "zeta " << zeta << " fine " << fine.restitution);
    BOOST_TEST(
        std::abs(fine.duration - exact.duration) <= 0.1 * duration_tolerance_in_steps<Step> * dt,
        "zeta " << zeta << " fine " << fine.duration);
  }
}
