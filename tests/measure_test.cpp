// Measures: stress tensor, void ratio, coordination with rattlers, unbalanced force, energy.
#define BOOST_TEST_MODULE measures
#include <boost/mpl/list.hpp>
#include <boost/test/unit_test.hpp>

#include <cmath>
#include <type_traits>

#include "gdem/catalogue.hpp"
#include "gdem/measure/coordination.hpp"
#include "gdem/measure/energy.hpp"
#include "gdem/measure/inertial_number.hpp"
#include "gdem/measure/stress.hpp"
#include "gdem/measure/unbalanced_force.hpp"
#include "gdem/measure/void_ratio.hpp"
#include "support.hpp"

using namespace gdem;
namespace tt = boost::test_tools;

namespace {
constexpr double round_off = 1e-12;
using Sim = Simulation<contact::LinearFrictionless, integrate::VelocityVerlet, cell::Fixed,
                       search::BruteForce>;

// Five discs of radius 1/2 in a 4 x 4 cell, kN = 100, no damping: a row of three with one
// contact across the x boundary, and a pair at 45 degrees. Every contact has overlap 0.1
// (fN = 10, branch length 0.9). Disc 3 moves at (0.3, -0.2).
Sim hand_built() {
  const double c = 0.9 / std::sqrt(2.0);
  auto p = test::discs<false>(test::square(4.0), {{Vec2(0.45, 1.0), 0.5},
                                                  {Vec2(1.35, 1.0), 0.5},
                                                  {Vec2(3.55, 1.0), 0.5},
                                                  {Vec2(2.5, 2.5), 0.5, Vec2(0.3, -0.2)},
                                                  {Vec2(2.5 + c, 2.5 + c), 0.5}});
  contact::LinearFrictionless::Params prm;
  prm.normal.kn = 100.0;
  prm.normal.zeta = 0.0;
  return Sim(contact::LinearFrictionless(prm), cell::Fixed(test::square(4.0)), search::BruteForce{},
             std::move(p), 1e-4);
}
}  // namespace

BOOST_AUTO_TEST_CASE(stress_of_a_hand_built_configuration_equals_its_hand_computed_value) {
  const Sim sim = hand_built();
  // Contacts along x: 2 x (10 x 0.9) in xx. At 45 degrees: 10 x 0.9 n n^T, n = (1, 1)/sqrt 2.
  // Kinetic: m v v^T with m = pi / 4. All over A = 16.
  const double m = pi / 4.0;
  const double sxx = (18.0 + 4.5 + m * 0.09) / 16.0;
  const double syy = (4.5 + m * 0.04) / 16.0;
  const double sxy = (4.5 - m * 0.06) / 16.0;
  const Mat2 s = sim.stress();
  BOOST_TEST(s(0, 0) == sxx, tt::tolerance(round_off));
  BOOST_TEST(s(1, 1) == syy, tt::tolerance(round_off));
  BOOST_TEST(s(0, 1) == sxy, tt::tolerance(round_off));
  BOOST_TEST(s(1, 0) == sxy, tt::tolerance(round_off));
  BOOST_TEST(measure::pressure(s) == 0.5 * (sxx + syy), tt::tolerance(round_off));
  BOOST_TEST(sim.contact_stress()(0, 0) == 22.5 / 16.0, tt::tolerance(round_off));
}

BOOST_AUTO_TEST_CASE(kinetic_stress_is_the_sum_of_m_v_v_over_every_disc) {
  // The driver sums the kinetic part in lanes of partial sums (whole blocks of discs and a
  // tail): 21 discs, two blocks and five left over, each with its own velocity.
  auto p = test::random_discs<false>(21, 0.1, 0.2, 11, 2.0);
  double xx = 0.0, xy = 0.0, yy = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    xx += p.mass[i] * p.v[i].x() * p.v[i].x();
    xy += p.mass[i] * p.v[i].x() * p.v[i].y();
    yy += p.mass[i] * p.v[i].y() * p.v[i].y();
  }
  const double area = 30.0 * 30.0;
  const Sim sim(contact::LinearFrictionless{}, cell::Fixed(test::square(30.0)),
                search::BruteForce{}, std::move(p), 1e-4);
  const Mat2 kinetic = sim.stress() - sim.contact_stress();
  BOOST_TEST(kinetic(0, 0) == xx / area, tt::tolerance(round_off));
  BOOST_TEST(kinetic(0, 1) == xy / area, tt::tolerance(round_off));
  BOOST_TEST(kinetic(1, 0) == xy / area, tt::tolerance(round_off));
  BOOST_TEST(kinetic(1, 1) == yy / area, tt::tolerance(round_off));
}

// A fixed cell's kernel sums no virial: stress() sums it from the pairs' stored forces when
// asked. A Controlled cell held still (every component strain-controlled at rate 0) sums it
// in the kernel at every evaluation (the first time in a standalone one). Both run the same
// frictional sample, so both ways must give the same virial: to rounding for the kick-drift
// steppers, which leave the positions where the forces saw them; Gear's corrector moves them
// after the forces: 1.2e-5 of the virial in this rattling sample, whose stiffest contacts have
// omega dt = 0.16.
using VirialSteppers =
    boost::mpl::list<integrate::VelocityVerlet, integrate::SymplecticEuler, integrate::Gear3>;
BOOST_AUTO_TEST_CASE_TEMPLATE(a_fixed_cells_virial_on_demand_is_the_kernels, Step, VirialSteppers) {
  auto p = test::random_discs<true>(300, 0.1, 0.3, 17, 1.0);
  const Mat2 h = test::square(test::side_for_void_ratio(p, 0.2));
  contact::LinearFrictional law({{1e4, 0.5}, {1.0, 0.5, 0.0}});
  cell::Control still;
  still.mass = 1.0;
  Simulation<contact::LinearFrictional, Step, cell::Fixed, search::VerletList> fixed(
      law, cell::Fixed(h), search::VerletList(0.05), p, 2e-4);
  Simulation<contact::LinearFrictional, Step, cell::Controlled, search::VerletList> held(
      law, cell::Controlled(h, still), search::VerletList(0.05), p, 2e-4);
  static_assert(!decltype(fixed)::sums_virial && decltype(held)::sums_virial);
  // (the evaluation at the start, standalone: the same sums to rounding for every stepper)
  const Mat2 start = held.contact_virial();
  BOOST_TEST((start - fixed.contact_virial()).norm() < 1e-12 * start.norm());
  double worst = 0.0;
  for (int round = 0; round < 5; ++round) {
    fixed.run(20);
    held.run(20);
    BOOST_REQUIRE(held.cell().h() == h);
    BOOST_REQUIRE(fixed.pairs().size() > 300u);
    const Mat2 a = fixed.contact_virial(), b = held.contact_virial();
    worst = std::max(worst, (a - b).norm() / b.norm());
    BOOST_REQUIRE(fixed.particles().s == held.particles().s);  // (the same trajectory)
  }
  BOOST_TEST_MESSAGE("largest relative difference " << worst);
  BOOST_TEST(worst < (std::is_same_v<Step, integrate::Gear3> ? 1e-4 : 1e-12));
}

BOOST_AUTO_TEST_CASE(void_ratio_is_cell_area_over_disc_area_minus_one) {
  const Sim sim = hand_built();
  const double solid = 5.0 * pi * 0.25;
  BOOST_TEST(measure::void_ratio(sim.particles().radius, sim.cell().area()) == 16.0 / solid - 1.0,
             tt::tolerance(round_off));
  BOOST_TEST(measure::mean_diameter(sim.particles().radius) == 1.0, tt::tolerance(round_off));
}

BOOST_AUTO_TEST_CASE(rattlers_are_removed_iteratively) {
  // Discs 0-3 all touch each other (6 contacts); disc 4 touches 0 and 1; a chain 4-5-6.
  const std::vector<std::pair<std::uint32_t, std::uint32_t>> c = {
      {0, 1}, {0, 2}, {0, 3}, {1, 2}, {1, 3}, {2, 3}, {0, 4}, {1, 4}, {4, 5}, {5, 6}};
  // With friction (>= 2 contacts): 6 goes, then 5; disc 4 keeps its two contacts.
  const auto fr = measure::coordination(7, c, measure::min_contacts_for(0.5));
  BOOST_TEST(fr.contacts == 10u);
  BOOST_TEST(fr.z == 20.0 / 7.0, tt::tolerance(round_off));
  BOOST_TEST(fr.rattlers == 2u);
  BOOST_TEST(fr.rattler_fraction == 2.0 / 7.0, tt::tolerance(round_off));
  BOOST_TEST(fr.contacts_star == 8u);
  BOOST_TEST(fr.z_star == 16.0 / 5.0, tt::tolerance(round_off));
  // Without friction (>= 3 contacts): 6, 5 and then 4 go; the four-disc core remains.
  const auto fl = measure::coordination(7, c, measure::min_contacts_for(0.0));
  BOOST_TEST(fl.rattlers == 3u);
  BOOST_TEST(fl.contacts_star == 6u);
  BOOST_TEST(fl.z_star == 3.0, tt::tolerance(round_off));
  // A network that is all rattlers.
  const auto none = measure::coordination(3, {{0, 1}}, 2);
  BOOST_TEST(none.rattlers == 3u);
  BOOST_TEST(none.z_star == 0.0);
}

BOOST_AUTO_TEST_CASE(coordination_of_a_simulation_counts_its_contacts) {
  const Sim sim = hand_built();
  const auto c = measure::coordination(sim);
  BOOST_TEST(c.contacts == 3u);
  BOOST_TEST(c.z == 6.0 / 5.0, tt::tolerance(round_off));
  BOOST_TEST(c.rattlers == 5u);  // nobody has 3 contacts
}

BOOST_AUTO_TEST_CASE(unbalanced_force_ratio_of_hand_built_forces) {
  const Sim sim = hand_built();
  // Net forces: disc 0 balanced (0), discs 1 and 2 unbalanced (10), the pair (10 each);
  // every contact carries 10: ratio = (40 / 5) / 10.
  BOOST_TEST(measure::unbalanced_force_ratio(sim) == 0.8, tt::tolerance(round_off));
}

BOOST_AUTO_TEST_CASE(kinetic_energy_counts_translation_and_spin) {
  auto p = test::discs<true>(test::square(4.0), {{Vec2(1, 1), 0.5, Vec2(0.3, -0.4), 2.0},
                                                 {Vec2(3, 3), 0.25, Vec2::Zero(), -1.0}});
  const double m0 = pi / 4.0, m1 = pi / 16.0;
  const double e = 0.5 * m0 * 0.25 + 0.5 * (0.5 * m0 * 0.25) * 4.0 + 0.5 * (0.5 * m1 / 16.0) * 1.0;
  BOOST_TEST(measure::kinetic_energy(p) == e, tt::tolerance(round_off));
  // Leaving out disc 1, which touches nothing (it spins, at rest), then disc 0 (it moves
  // and spins).
  const double e1 = 0.5 * (0.5 * m1 / 16.0);
  BOOST_TEST(measure::kinetic_energy_of_touching(p, {1, 0}) == e - e1, tt::tolerance(round_off));
  BOOST_TEST(measure::kinetic_energy_of_touching(p, {0, 1}) == e1, tt::tolerance(round_off));
}

BOOST_AUTO_TEST_CASE(inertial_number_and_shear_rate_are_inverse) {
  const double i = measure::inertial_number(2e-3, 0.375, 1.0, 4.0);
  BOOST_TEST(i == 2e-3 * 0.375 * 0.5, tt::tolerance(round_off));
  BOOST_TEST(measure::shear_rate_for(i, 0.375, 1.0, 4.0) == 2e-3, tt::tolerance(round_off));
}

BOOST_AUTO_TEST_CASE(simple_shear_stress_is_positive_against_the_imposed_shear) {
  Mat2 s;
  s << 1.0, -0.3, -0.3, 1.0;  // contacts along the compressive direction (1, -1)
  BOOST_TEST(measure::simple_shear_stress(s) == 0.3, tt::tolerance(round_off));
  BOOST_TEST(measure::deviator(s) == 0.3, tt::tolerance(round_off));
}
