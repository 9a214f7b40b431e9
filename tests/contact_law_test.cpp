// Contact laws: properties shared by every law, and the physics of each one.
#define BOOST_TEST_MODULE contact laws
#include <boost/mpl/list.hpp>
#include <boost/test/unit_test.hpp>

#include <cmath>
#include <type_traits>

#include "gdem/catalogue.hpp"
#include "support.hpp"

using namespace gdem;
// Every law: no force apart, Newton's third law. A new law is added here.
using Laws = boost::mpl::list<contact::LinearFrictional, contact::LinearFrictionless>;
// The laws whose normal slot is the linear spring-dashpot (contact::LinearNormal).
using LinearLaws = boost::mpl::list<contact::LinearFrictional, contact::LinearFrictionless>;

namespace {
constexpr double round_off = 1e-12;  // relative tolerance for results exact up to rounding

template <class Law>
using PairSim = Simulation<Law, integrate::VelocityVerlet, cell::Fixed, search::BruteForce>;

template <class Law>
PairSim<Law> two_discs(double gap, Vec2 v1, double omega0 = 0.0) {
  const Mat2 h = test::square(10.0);
  auto p = test::discs<Law::produces_torque>(
      h, {{Vec2(4.0, 5.0), 0.5, Vec2::Zero(), omega0}, {Vec2(5.0 + gap, 5.0), 0.5, v1}});
  return PairSim<Law>(Law{}, cell::Fixed(h), search::BruteForce{}, std::move(p), 1e-4);
}

// One step of a pair with reduced mass 1/2: overlap, its rate, and a slip rate held for dt.
ContactKinematics pair_kinematics(double overlap, double rate, double slip_rate, double dt = 1e-4) {
  return {overlap, rate, slip_rate, 0.5, slip_rate * dt, std::sqrt(0.5)};
}
}  // namespace

BOOST_AUTO_TEST_CASE_TEMPLATE(no_force_without_overlap, Law, Laws) {
  auto sim = two_discs<Law>(1e-9, Vec2(-1e-6, 0.0));  // a hair apart, approaching
  BOOST_TEST(sim.pairs().size() == 0u);
  for (const auto& f : sim.particles().f) BOOST_TEST(f.norm() == 0.0);
  sim.step();  // still apart after one step (moves 1e-10)
  for (const auto& f : sim.particles().f) BOOST_TEST(f.norm() == 0.0);
}

BOOST_AUTO_TEST_CASE_TEMPLATE(forces_obey_newtons_third_law, Law, Laws) {
  auto p = test::random_discs<Law::produces_torque>(200, 0.1, 0.3, 7, 1.0);
  const double l = test::side_for_void_ratio(p, 0.3);
  PairSim<Law> sim(Law{}, cell::Fixed(test::square(l)), search::BruteForce{}, std::move(p), 1e-4);
  sim.run(20);
  Vec2 total = Vec2::Zero();
  double scale = 0.0;
  for (const auto& f : sim.particles().f) {
    total += f;
    scale += f.norm();
  }
  BOOST_TEST(sim.pairs().size() > 100u);
  BOOST_TEST(total.norm() <= round_off * scale);
}

BOOST_AUTO_TEST_CASE_TEMPLATE(normal_force_is_never_attractive, Law, LinearLaws) {
  const Law law{};
  typename Law::History hist{};
  // Receding fast with a small overlap: the spring-dashpot sum is negative, the force is 0,
  // and so is the tangential force however fast the contact slips (Coulomb: |ft| <= mu fn).
  const auto c = law.evaluate(pair_kinematics(1e-4, -10.0, 5.0, 1e-4), hist);
  BOOST_TEST(c.fn == 0.0);
  BOOST_TEST(c.ft == 0.0);
}

BOOST_AUTO_TEST_CASE_TEMPLATE(normal_force_is_spring_plus_dashpot, Law, LinearLaws) {
  typename Law::Params prm;
  prm.normal.kn = 2e4;
  prm.normal.zeta = 0.3;
  const Law law(prm);
  typename Law::History hist{};
  const double h = 2e-3, rate = 0.05, m = 0.5;
  const double expected = 2e4 * h + 2.0 * 0.3 * std::sqrt(2e4 * m) * rate;
  BOOST_TEST(law.evaluate(pair_kinematics(h, rate, 0.0, 1e-4), hist).fn == expected,
             boost::test_tools::tolerance(round_off));
}

BOOST_AUTO_TEST_CASE(tangential_force_sticks_elastically_then_slides_at_coulomb_limit) {
  contact::LinearFrictional::Params prm;
  prm.normal.kn = 1e4;
  prm.normal.zeta = 0.7;
  prm.tangential.kt_over_kn = 0.5;
  prm.tangential.mu = 0.3;
  const contact::LinearFrictional law(prm);
  const double kt = 0.5e4, h0 = 1e-3, fn = 1e4 * h0, v = 0.02, dt = 1e-4;
  contact::LinearFrictional::History hist{};
  int stick_steps = 0, slide_steps = 0;
  double ft = 0.0;
  for (int n = 1; n <= 600; ++n) {
    ft = law.evaluate(pair_kinematics(h0, 0.0, v, dt), hist).ft;
    const double elastic = kt * n * v * dt;  // fT = kT u, u = n v dt
    if (elastic <= 0.3 * fn) {
      ++stick_steps;
      BOOST_TEST(ft == elastic, boost::test_tools::tolerance(round_off));
    } else {
      ++slide_steps;
      BOOST_TEST(ft == 0.3 * fn, boost::test_tools::tolerance(round_off));
    }
  }
  BOOST_TEST(stick_steps == 300);  // kT n v dt reaches mu fN = 3 at n = 300
  BOOST_TEST(slide_steps == 300);
  // Reversing the slip unloads the spring elastically from the cap, then slides backwards.
  for (int n = 1; n <= 10; ++n) {
    ft = law.evaluate(pair_kinematics(h0, 0.0, -v, dt), hist).ft;
    BOOST_TEST(ft == 0.3 * fn - kt * n * v * dt, boost::test_tools::tolerance(round_off));
  }
  for (int n = 0; n < 700; ++n) ft = law.evaluate(pair_kinematics(h0, 0.0, -v, dt), hist).ft;
  BOOST_TEST(ft == -0.3 * fn, boost::test_tools::tolerance(round_off));
}

BOOST_AUTO_TEST_CASE(friction_opposes_the_slip_of_a_spinning_disc) {
  // Disc 0 spins counter-clockwise against disc 1 at rest (n = +x, t = +y). Its contact
  // point moves along +t, so the slip rate of 1 relative to 0 is -R w and, after one step,
  // u = -R w dt: friction pulls disc 0 along -t and its torque R fT opposes the spin.
  using Law = contact::LinearFrictional;
  const double omega = 2.0, radius = 0.5, kt = 1e4, dt = 1e-4;
  auto sim = two_discs<Law>(-1e-3, Vec2::Zero(), omega);
  sim.step();  // velocity Verlet: the force sees the half-kicked spin, still exactly w
  const auto& a = sim.particles().angular;
  BOOST_TEST(sim.pairs().size() == 1u);
  BOOST_TEST(a.torque[0] * a.omega[0] < 0.0);
  BOOST_TEST(a.torque[1] == a.torque[0], boost::test_tools::tolerance(round_off));
  BOOST_TEST(a.torque[0] / radius == -kt * radius * omega * dt,
             boost::test_tools::tolerance(round_off));
  BOOST_TEST(sim.particles().f[0].y() == -kt * radius * omega * dt,
             boost::test_tools::tolerance(round_off));
}

BOOST_AUTO_TEST_CASE(history_is_erased_on_separation) {
  using Law = contact::LinearFrictional;
  Law::Params prm;
  prm.tangential.mu = 10.0;  // stays elastic: fT = kT u
  const Law law(prm);
  const Mat2 h = test::square(10.0);
  // Disc 1 slides past disc 0 along y while overlapping, then the pair is separated and
  // brought back: the spring restarts from zero.
  // A Verlet list (one level: its list is its skin's) keeps the opened pair in the list: the
  // driver itself must erase the spring.
  auto p = test::discs<true>(h, {{Vec2(4.0, 5.0), 0.5}, {Vec2(4.999, 5.0), 0.5, Vec2(0.0, 0.01)}});
  Simulation<Law, integrate::VelocityVerlet, cell::Fixed, search::VerletList> sim(
      law, cell::Fixed(h), search::VerletList(0.5, 0.5), std::move(p), 1e-4);
  sim.run(10);
  BOOST_TEST(sim.history().size() == 1u);
  BOOST_TEST(sim.history()[0].u == 10 * 0.01 * 1e-4, boost::test_tools::tolerance(0.05));
  sim.particles().s[1].x() += 0.01;  // apart (0.1 in a cell of 10), still in the list
  sim.step();
  BOOST_TEST_REQUIRE(sim.pairs().size() == 1u);
  BOOST_TEST(sim.history()[0].u == 0.0);
  sim.particles().s[1].x() -= 0.01;  // together again
  sim.step();
  BOOST_TEST(sim.history()[0].u == 0.01 * 1e-4, boost::test_tools::tolerance(0.05));  // one step
}

BOOST_AUTO_TEST_CASE(frictionless_law_has_no_history_and_no_torque) {
  static_assert(std::is_empty_v<contact::LinearFrictionless::History>,
                "a frictionless law must carry no tangential history");
  static_assert(!contact::LinearFrictionless::produces_torque,
                "a frictionless law must produce no torque");
  const contact::LinearFrictionless law{};
  contact::LinearFrictionless::History hist;
  BOOST_TEST(law.evaluate(pair_kinematics(1e-3, 0.0, 5.0, 1e-4), hist).ft == 0.0);
  BOOST_TEST(law.friction_coefficient() == 0.0);
}

BOOST_AUTO_TEST_CASE(unphysical_parameters_are_rejected) {
  contact::LinearFrictional::Params prm;
  prm.normal.kn = 0.0;
  BOOST_CHECK_THROW(contact::LinearFrictional{prm}, std::invalid_argument);
  prm = {};
  prm.normal.zeta = 1.0 + 1e-9;  // critical damping (1) is the largest accepted
  BOOST_CHECK_THROW(contact::LinearFrictional{prm}, std::invalid_argument);
  prm.normal.zeta = -1e-9;
  BOOST_CHECK_THROW(contact::LinearFrictional{prm}, std::invalid_argument);
  prm = {};
  prm.tangential.mu = -0.1;
  BOOST_CHECK_THROW(contact::LinearFrictional{prm}, std::invalid_argument);
  prm = {};
  prm.tangential.kt_over_kn = 0.0;
  BOOST_CHECK_THROW(contact::LinearFrictional{prm}, std::invalid_argument);
}
