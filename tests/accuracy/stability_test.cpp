// Stability limits: the critical time step of each integrator on the stiffest smooth mode
// of a pre-compressed periodic chain, against theory where there is one.
#define BOOST_TEST_MODULE stability
#include <boost/test/unit_test.hpp>

#include <cmath>

#include "gdem/catalogue.hpp"
#include "gdem/measure/elastic_energy.hpp"
#include "gdem/measure/energy.hpp"
#include "support.hpp"

using namespace gdem;
using test::Steppers;

namespace {
constexpr double kn = 1e4;

// Whether the chain's zone-boundary mode (omega = 2 sqrt(kN/m), the highest mode of a chain)
// stays bounded for 4000 steps of dt = w_dt / omega.
template <class Step>
bool stable(double w_dt, double zeta) {
  using Sim = Simulation<contact::LinearFrictionless, Step, cell::Fixed, search::BruteForce>;
  const double a = 1e-4;
  auto [p, h, spacing] = test::alternating_chain<false>(0.02, Vec2(a, 0.0));
  const double omega = 2.0 * std::sqrt(kn / p.mass[0]);
  contact::LinearFrictionless::Params prm;
  prm.normal.kn = kn;
  prm.normal.zeta = zeta;
  Sim sim(contact::LinearFrictionless(prm), cell::Fixed(h), search::BruteForce{}, std::move(p),
          w_dt / omega);
  for (int n = 0; n < 4000; ++n) {
    sim.step();
    const double u = (h * sim.particles().s[0]).x() - 0.5 * spacing;
    if (!(std::abs(u) < 100.0 * a)) return false;  // grew a hundredfold: unstable
  }
  return true;
}

// The critical omega dt, by bisection between a stable and an unstable value.
template <class Step>
double critical(double zeta) {
  double lo = 0.1, hi = 4.0;
  BOOST_REQUIRE(stable<Step>(lo, zeta));
  BOOST_REQUIRE(!stable<Step>(hi, zeta));
  while (hi - lo > 1e-3) {
    const double mid = 0.5 * (lo + hi);
    (stable<Step>(mid, zeta) ? lo : hi) = mid;
  }
  return lo;
}
}  // namespace

BOOST_AUTO_TEST_CASE_TEMPLATE(critical_time_step_matches_the_declared_table, Step, Steppers) {
  for (double zeta : {0.0, 0.3, 0.7, 0.98, 1.0}) {
    const double measured = critical<Step>(zeta);
    BOOST_TEST_MESSAGE("order " << Step::order << ": zeta " << zeta << " critical omega dt "
                                << measured);
    BOOST_TEST(measured == Step::stability_limit(zeta), boost::test_tools::tolerance(0.01));
  }
  if constexpr (!std::is_same_v<Step, integrate::Gear3>)
    BOOST_TEST(Step::stability_limit(0.0) == 2.0, boost::test_tools::tolerance(0.001));  // theory
}
