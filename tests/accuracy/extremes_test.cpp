// Scenes at the edges of what gdem models: one or two discs in a periodic cell, extreme
// friction and stiffness. Each asserts the behaviour physics expects.
#define BOOST_TEST_MODULE extremes
#include <boost/test/unit_test.hpp>

#include <cmath>

#include "gdem/catalogue.hpp"
#include "gdem/measure/elastic_energy.hpp"
#include "gdem/measure/energy.hpp"
#include "support.hpp"

using namespace gdem;
namespace tt = boost::test_tools;

BOOST_AUTO_TEST_CASE(a_lone_disc_crosses_the_periodic_cell_in_free_flight) {
  using Sim =
      Simulation<contact::LinearFrictional, integrate::Gear3, cell::Fixed, search::VerletList>;
  const double side = 3.0, dt = 1e-3;
  auto p = test::discs<true>(test::square(side), {{Vec2(0.5, 0.5), 0.4, Vec2(1.3, -0.7), 2.0}});
  Sim sim(contact::LinearFrictional{}, cell::Fixed(test::square(side)), search::VerletList(0.1),
          std::move(p), dt);
  sim.run(20000);  // 26 and 14 periods crossed
  const Vec2 r = side * sim.particles().s[0];
  const Vec2 expected = Vec2(0.5, 0.5) + 20.0 * Vec2(1.3, -0.7);
  const Vec2 d = r - expected;
  BOOST_TEST(std::abs(d.x() - side * std::round(d.x() / side)) < 1e-9);
  BOOST_TEST(std::abs(d.y() - side * std::round(d.y() / side)) < 1e-9);
  BOOST_TEST(sim.pairs().size() == 0u);
  BOOST_TEST(sim.particles().angular.omega[0] == 2.0);  // nothing touches it
}

BOOST_AUTO_TEST_CASE(two_discs_collide_through_the_boundary_without_losing_energy) {
  // Two discs in a cell 2.2 diameters wide keep colliding through its faces; undamped and
  // frictionless, the energy is conserved over hundreds of collisions.
  using Sim = Simulation<contact::LinearFrictionless, integrate::VelocityVerlet, cell::Fixed,
                         search::VerletList>;
  const double side = 2.2;
  auto p = test::discs<false>(test::square(side), {{Vec2(0.5, 1.1), 0.5, Vec2(1.0, 0.0)},
                                                   {Vec2(1.6, 1.1), 0.5, Vec2(-1.0, 0.0)}});
  contact::LinearFrictionless::Params prm;
  prm.normal.zeta = 0.0;
  const double dt = 0.01 * std::sqrt(p.mass[0] / prm.normal.kn);
  Sim sim(contact::LinearFrictionless(prm), cell::Fixed(test::square(side)),
          search::VerletList(0.05), std::move(p), dt);
  const double e0 = measure::kinetic_energy(sim.particles());
  int collisions = 0;
  bool touching = false;
  double worst = 0.0;
  for (int n = 0; n < 200000; ++n) {
    sim.step();
    const bool now = sim.particles().f[0].norm() > 0.0;
    collisions += now && !touching;
    touching = now;
    const double e = measure::kinetic_energy(sim.particles()) + measure::normal_elastic_energy(sim);
    worst = std::max(worst, std::abs(e - e0) / e0);
  }
  BOOST_TEST_MESSAGE(collisions << " collisions, max relative energy error " << worst);
  BOOST_TEST(collisions > 100);
  BOOST_TEST(worst < 1e-3);
}

BOOST_AUTO_TEST_CASE(very_high_friction_is_still_capped_by_coulomb) {
  // mu = 10: the spring sticks while the discs press, and as they separate (fN -> 0) the
  // cap catches it: |fT| / fN reaches 10 and never exceeds it.
  using Sim =
      Simulation<contact::LinearFrictional, integrate::Gear3, cell::Fixed, search::BruteForce>;
  contact::LinearFrictional::Params prm;
  prm.tangential.mu = 10.0;
  auto p = test::discs<true>(test::square(10.0),
                             {{Vec2(4.0, 5.0), 0.5}, {Vec2(4.999, 5.0), 0.5, Vec2(0.0, 0.02)}});
  Sim sim(contact::LinearFrictional(prm), cell::Fixed(test::square(10.0)), search::BruteForce{},
          std::move(p), 1e-5);
  double worst_ratio = 0.0;
  for (int n = 0; n < 2000 && sim.pairs().size() == 1u; ++n) {
    sim.step();
    sim.for_each_contact([&](auto, auto, const Vec2& r, const Vec2& f) {
      const Vec2 nrm = r.normalized();
      const double fn = -f.dot(nrm), ft = f.dot(perp(nrm));
      worst_ratio = std::max(worst_ratio, std::abs(ft) / fn);
    });
  }
  BOOST_TEST(worst_ratio > 9.99);
  BOOST_TEST(worst_ratio <= 10.0 * (1.0 + 1e-9));
}

BOOST_AUTO_TEST_CASE(stiffness_from_soft_to_very_stiff_gives_the_same_restitution) {
  // The restitution of a linear spring-dashpot collision depends on zeta only: kappa from
  // 1e2 to 1e7 at the same dt factor gives the same e (to the sampling of the contact start).
  using Sim =
      Simulation<contact::LinearFrictionless, integrate::Gear3, cell::Fixed, search::BruteForce>;
  double first = -1.0;
  for (double kn : {1e2, 1e4, 1e7}) {
    auto p = test::discs<false>(
        test::square(10.0),
        {{Vec2(4.0, 5.0), 0.5, Vec2(0.05, 0.0)}, {Vec2(5.0 + 1e-9, 5.0), 0.5, Vec2(-0.05, 0.0)}});
    contact::LinearFrictionless::Params prm;
    prm.normal.kn = kn;
    prm.normal.zeta = 0.5;
    const double dt = 0.02 * std::sqrt(p.mass[0] / kn);
    Sim sim(contact::LinearFrictionless(prm), cell::Fixed(test::square(10.0)), search::BruteForce{},
            std::move(p), dt);
    bool touched = false;
    for (int n = 0; n < 100000; ++n) {
      sim.step();
      const bool f = sim.particles().f[0].norm() > 0.0;
      if (touched && !f) break;
      touched = touched || f;
    }
    const double e = (sim.particles().v[1].x() - sim.particles().v[0].x()) / 0.1;
    BOOST_TEST_MESSAGE("kn " << kn << ": e = " << e);
    if (first < 0.0) first = e;
    BOOST_TEST(e == first, tt::tolerance(1e-4));
  }
}
