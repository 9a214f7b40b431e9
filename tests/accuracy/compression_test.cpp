// Stress control: isotropic compressions reach and hold their target; frictionless
// packings come out isostatic (Z* -> 4).
#define BOOST_TEST_MODULE compression
#include <boost/test/unit_test.hpp>

#include <algorithm>
#include <cmath>
#include <random>

#include "gdem/catalogue.hpp"
#include "gdem/measure/coordination.hpp"
#include "gdem/measure/energy.hpp"
#include "gdem/measure/void_ratio.hpp"
#include "gdem/prep/agitate.hpp"
#include "gdem/prep/equilibrium.hpp"
#include "gdem/prep/lattice.hpp"

using namespace gdem;

namespace {
constexpr double sigma0 = 1.0;
// Held, the stress fluctuates about its target (a 256-disc packing under the cell's control:
// about 2.5e-4 sigma0 rms from one check to the next), and now and then the packing
// rearranges (a jump of sigma_xy), which throws a value out by up to 2.2e-3 before the
// cell restores it. Five realisations of the frictional hold (seeds 4-8, after a rounding-
// level change of the kinetic stress, 2026-12-17): every value within 4.6e-4 to 2.2e-3 of
// sigma0, the 20-check mean within 2.3e-5 to 2.3e-4. Hence a mean within 5e-4 and every value
// within 5e-3 (a controller aiming a tenth of a percent off fails the mean; one that does
// not settle, both).
// The earlier bounds, 2e-4 and 2e-3 (1e-3 before that), were set from one realisation.
constexpr double mean_tolerance = 5e-4, instant_tolerance = 5e-3;

template <class Sim>
Sim compressed_gas(std::size_t side, double mu, std::uint64_t seed) {
  prep::LatticeSpec spec;
  spec.nx = spec.ny = side;
  spec.seed = seed;
  auto sample = prep::square_lattice<Sim::rotating>(spec);
  std::mt19937_64 rng(seed);
  prep::random_velocities(sample.particles, 0.05 * double(sample.particles.size()), rng);
  typename Sim::LawType::Params prm;
  prm.normal.kn = 1e4 * sigma0;
  if constexpr (Sim::rotating) prm.tangential.mu = mu;
  double m_min = 1e300;
  for (double m : sample.particles.mass) m_min = std::min(m_min, m);
  const double dt = 0.02 * std::sqrt(m_min / prm.normal.kn);
  const auto control =
      cell::Control::isotropic(sigma0, cell::Controlled::default_mass(sample.particles));
  return Sim(typename Sim::LawType(prm), cell::Controlled(sample.h, control),
             search::VerletList(0.025), std::move(sample.particles), dt);
}
}  // namespace

BOOST_AUTO_TEST_CASE(frictional_compression_reaches_and_holds_the_target_stress) {
  auto sim = compressed_gas<catalogue::FrictionalControlled>(16, 0.5, 4);  // N = 256
  const auto st = prep::run_to_equilibrium(sim, prep::EquilibriumRule{}, 0.2, [](const auto&) {});
  BOOST_TEST_MESSAGE("mu = 0.5, N = 256: equilibrium after " << st.steps
                                                             << " steps, e = " << st.void_ratio);
  BOOST_REQUIRE(st.converged);
  constexpr int checks = 20;
  Mat2 mean = Mat2::Zero();
  for (int check = 0; check < checks; ++check) {
    const Mat2 s = sim.stress() / sigma0;
    mean += s / checks;
    BOOST_TEST(std::abs(s(0, 0) - 1.0) <= instant_tolerance,
               "check " << check << ": sigma_xx - 1 = " << s(0, 0) - 1.0);
    BOOST_TEST(std::abs(s(1, 1) - 1.0) <= instant_tolerance,
               "check " << check << ": sigma_yy - 1 = " << s(1, 1) - 1.0);
    sim.run(2000);
  }
  BOOST_TEST_MESSAGE("held over 40000 steps: mean sigma_xx - 1 = "
                     << mean(0, 0) - 1.0 << ", sigma_yy - 1 = " << mean(1, 1) - 1.0);
  BOOST_TEST(std::abs(mean(0, 0) - 1.0) <= mean_tolerance);
  BOOST_TEST(std::abs(mean(1, 1) - 1.0) <= mean_tolerance);
  const auto c = measure::coordination(sim);
  BOOST_TEST_MESSAGE("Z* = " << c.z_star << ", x0 = " << c.rattler_fraction);
  BOOST_TEST(c.z_star > 3.0);  // frictional packings are hypostatic relative to 4
  BOOST_TEST(c.z_star < 4.0);

  // The rule's kinetic energy counts the discs in contact only: a disc in free flight (disc 0
  // shrunk to a hundredth of its radius, so it touches nothing) does not hold the compression
  // back, while the same speed given to a disc in contact breaks the rule.
  auto& p = sim.particles();
  p.radius[0] *= 0.01;
  sim.restart();
  const auto touching = measure::touching(sim);
  BOOST_REQUIRE(!touching[0]);
  const auto other = std::size_t(std::find(touching.begin(), touching.end(), 1) - touching.begin());
  BOOST_REQUIRE(other < p.size());
  // (After the 40000 steps held the packing's own kinetic energy is near the rule's bound,
  // 1.4e-8 and 1.7e-8 against 1e-8 in two native builds: the checks are on what a speed adds.)
  const double settled = prep::equilibrium_status(sim).kinetic;
  p.v[0] = Vec2(0.01, 0.0);  // (0.01 sqrt(sigma0 / rho): 1.6e-7 N sigma0 d^2 if counted)
  BOOST_TEST(prep::equilibrium_status(sim).kinetic == settled);
  p.v[0].setZero();
  p.v[other] += Vec2(0.01, 0.0);
  BOOST_TEST(prep::equilibrium_status(sim).kinetic - settled >
             10.0 * prep::EquilibriumRule{}.kinetic_energy);
}

BOOST_AUTO_TEST_CASE(frictionless_compression_ends_isostatic) {
  auto sim = compressed_gas<catalogue::FrictionlessControlled>(20, 0.0, 9);  // N = 400
  const auto st = prep::run_to_equilibrium(sim, prep::EquilibriumRule{}, 0.2, [](const auto&) {});
  BOOST_REQUIRE(st.converged);
  const auto c = measure::coordination(sim);
  const double e = measure::void_ratio(sim.particles().radius, sim.cell().area());
  BOOST_TEST_MESSAGE("mu = 0, N = 400: " << st.steps << " steps, e = " << e << ", Z* = " << c.z_star
                                         << ", x0 = " << c.rattler_fraction);
  BOOST_TEST(std::abs(c.z_star - 4.0) <= 0.1);
  BOOST_TEST(e > 0.17);  // the study's frictionless packing: e = 0.1865
  BOOST_TEST(e < 0.20);
}
