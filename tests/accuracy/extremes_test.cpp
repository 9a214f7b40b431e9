// Scenes at the edges of what gdem models: one or two discs in a periodic cell, extreme
// friction and stiffness. Each asserts the behaviour physics expects.
#define BOOST_TEST_MODULE extremes
#include <boost/test/unit_test.hpp>

#include <cmath>
#include <map>
#include <random>
#include <set>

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
  double lowest = 1.0, highest = 0.0;
  for (double kn : {1e2, 1e4, 1e7}) {
    auto p = test::discs<false>(
        test::square(10.0),
        {{Vec2(4.0, 5.0), 0.5, Vec2(0.05, 0.0)}, {Vec2(5.0 + 1e-9, 5.0), 0.5, Vec2(-0.05, 0.0)}});
    contact::LinearFrictionless::Params prm;
    prm.normal.kn = kn;
    prm.normal.zeta = 0.5;
    const double dt = 0.02 * std::sqrt(p.mass[0] / kn), m_ij = 0.5 * p.mass[0];
    Sim sim(contact::LinearFrictionless(prm), cell::Fixed(test::square(10.0)), search::BruteForce{},
            std::move(p), dt);
    const double e = test::collide(sim, 0.1);
    // (the clamped dashpot's e depends on zeta alone; collision_test's tolerance at this dt)
    const double exact = test::clamped_collision(kn, m_ij, 0.5).restitution;
    BOOST_TEST_MESSAGE("kn " << kn << ": e = " << e << " (exact " << exact << ")");
    BOOST_TEST(std::abs(e - exact) <= 0.005, "kn " << kn);
    lowest = std::min(lowest, e);
    highest = std::max(highest, e);
  }
  BOOST_TEST(highest - lowest <= 1e-4 * lowest);
}

BOOST_AUTO_TEST_CASE(simple_shear_to_gamma_5_remaps_without_losing_a_contact_or_spring) {
  // A dense frictional sample sheared at constant volume to gamma = 5: the cell is remapped
  // (Lees-Edwards) at gamma = 0.5, 1.5, ... 4.5. Across every step, and those steps above
  // all, no pair that carries a normal force before and after the step may lose its
  // tangential spring (a spring below the Coulomb cap may change in one step by no more than
  // that step's slip), and no deep contact (overlap > 1 % of the smaller radius) may vanish.
  using Sim = Simulation<contact::LinearFrictional, integrate::VelocityVerlet, cell::Controlled,
                         search::VerletList>;
  auto p = test::random_discs<true>(144, 0.4, 0.6, 21);
  const double side = test::side_for_void_ratio(p, 0.2);
  contact::LinearFrictional law({{1e4, 0.7}, {1.0, 0.5, 0.0}});
  const double dt = 0.02 * std::sqrt(pi * 0.16 / 1e4);
  cell::Control strain;
  Sim sim(law, cell::Controlled(test::square(side), strain), search::VerletList(0.05), std::move(p),
          dt);
  sim.run(20000);  // the random overlaps relax into a jammed, compressed packing
  strain.velocity_gradient(0, 1) = 1.0;  // gamma_dot dt = 1.4e-4: 3.5e4 steps to gamma = 5
  sim.cell().set_control(strain);
  sim.run(100);  // past the jump of the affine velocity
  struct Pair {
    double u, overlap_ratio;
    bool loaded;        ///< carries a normal force
    bool sliding;       ///< the spring at the Coulomb cap, kT |u| = mu fN
    double slip_bound;  ///< the most the last step can have slid the contact
  };
  const double kt = law.params().tangential.kt_over_kn * law.normal_stiffness(),
               mu = law.friction_coefficient();
  auto contacts = [&] {
    std::map<std::pair<std::uint32_t, std::uint32_t>, Pair> m;
    const auto& pr = sim.pairs();
    const auto& q = sim.particles();
    const Mat2& h = sim.cell().h();
    std::map<std::pair<std::uint32_t, std::uint32_t>, double> fn;
    sim.for_each_contact([&](std::size_t i, std::size_t j, const Vec2& r, const Vec2& f) {
      fn[{std::uint32_t(i), std::uint32_t(j)}] = -f.dot(r.normalized());
    });
    for (std::size_t k = 0; k < pr.size(); ++k) {
      const auto i = pr.i[k], j = pr.j[k];
      const Vec2 r = h * (q.s[j] - q.s[i] + pr.shift[k]);
      const double gap = q.radius[i] + q.radius[j] - r.norm();
      if (gap <= 0.0) continue;
      const auto f = fn.find({i, j});
      const double u = sim.history()[k].u;
      // |slip| <= |relative displacement| + R_i |dtheta_i| + R_j |dtheta_j| over the step,
      // dt times velocity Verlet's half-step velocities (recovered from the end-of-step ones)
      const double dt = sim.dt();
      const auto half_v = [&](std::uint32_t d) {
        return q.v[d] - 0.5 * dt * q.inv_mass[d] * q.f[d];
      };
      const auto half_w = [&](std::uint32_t d) {
        return q.angular.omega[d] - 0.5 * dt * q.angular.inv_inertia[d] * q.angular.torque[d];
      };
      const Vec2 du = dt * (half_v(j) - half_v(i) + sim.cell().velocity_gradient() * r);
      m[{i, j}] = {
          u, gap / std::min(q.radius[i], q.radius[j]), f != fn.end(),
          f != fn.end() && kt * std::abs(u) >= (1.0 - 1e-9) * mu * f->second,
          du.norm() + dt * (q.radius[i] * std::abs(half_w(i)) + q.radius[j] * std::abs(half_w(j)))};
    }
    return m;
  };
  int remaps = 0, lost_springs = 0, lost_contacts = 0;
  double worst_slip_ratio = 0.0;
  std::size_t springs_across_remaps = 0;
  auto before = contacts();
  double hxy = sim.cell().h()(0, 1);
  while (sim.cell().accumulated_strain()(0, 1) < 5.0) {
    sim.step();
    auto after = contacts();
    const bool remapped = std::abs(sim.cell().h()(0, 1) - hxy) > 0.5 * side;
    hxy = sim.cell().h()(0, 1);
    remaps += remapped;
    for (const auto& [key, b] : before) {
      const auto it = after.find(key);
      if (it == after.end()) {
        lost_contacts += b.overlap_ratio > 0.01;
        continue;
      }
      // A spring below the cap after the step, the contact loaded throughout, changes by the
      // step's slip (the spring's length u, projected on the turning contact frame at
      // mid-step: a few per cent more than |slip| allows for that). One that changes by more
      // than that, and by a tenth of itself, was dropped or mixed up with another's.
      const auto& a = it->second;
      const double change = std::abs(a.u - b.u);
      lost_springs += b.loaded && a.loaded && !a.sliding && change > 0.1 * std::abs(b.u) &&
                      change > 1.05 * a.slip_bound + 1e-12;
      worst_slip_ratio = std::max(
          worst_slip_ratio,
          b.loaded && a.loaded && !a.sliding && a.slip_bound > 0.0 ? change / a.slip_bound : 0.0);
      if (remapped) springs_across_remaps += b.u != 0.0;
    }
    before = std::move(after);
  }
  BOOST_TEST_MESSAGE(remaps << " remaps, " << springs_across_remaps
                            << " springs carried across them, " << sim.steps() << " steps, "
                            << before.size() << " contacts at the end; largest change of a spring "
                            << worst_slip_ratio << " of the step's slip bound");
  BOOST_TEST(remaps == 5);
  BOOST_TEST(springs_across_remaps > 5u * 100u);
  BOOST_TEST(lost_springs == 0);
  BOOST_TEST(lost_contacts == 0);
}

BOOST_AUTO_TEST_CASE(size_ratio_10_neighbour_lists_stay_exact_and_bounded) {
  // A bidisperse packing with radii 0.1 and 1 (ratio 10, equal areas of each): the cell and
  // Verlet lists hold exactly the brute-force contacts, and the Verlet list is not swamped
  // by the bins sized for the large discs: it holds at most a few times the pairs within
  // reach.
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Particles<false> p;
  for (int k = 0; k < 800; ++k) p.add(Vec2(u(rng), u(rng)), 0.1, 1.0);
  for (int k = 0; k < 8; ++k) p.add(Vec2(u(rng), u(rng)), 1.0, 1.0);
  const Mat2 h = test::square(test::side_for_void_ratio(p, 0.3));
  auto pairs_of = [&](auto search) {
    Simulation<contact::LinearFrictionless, integrate::VelocityVerlet, cell::Fixed,
               decltype(search)>
        sim({}, cell::Fixed(h), std::move(search), p, 1e-4);
    std::set<std::pair<std::size_t, std::size_t>> touching;
    sim.for_each_contact([&](std::size_t i, std::size_t j, const Vec2&, const Vec2&) {
      touching.insert({i, j});
    });
    return std::pair{touching, sim.pairs().size()};
  };
  const auto [exact, all] = pairs_of(search::BruteForce{});
  const auto [by_cells, listed_cells] = pairs_of(search::CellList{});
  const auto [by_verlet, listed_verlet] = pairs_of(search::VerletList(0.02));
  BOOST_TEST(exact.size() > 300u);
  BOOST_TEST((by_cells == exact));
  BOOST_TEST((by_verlet == exact));
  // Pairs within reach + skin: the list's own criterion, not the bins'.
  BOOST_TEST(listed_verlet < 3 * exact.size());
  BOOST_TEST(listed_cells < 3 * exact.size());
  BOOST_TEST_MESSAGE(exact.size() << " contacts; lists hold " << listed_cells << " (cell) and "
                                  << listed_verlet << " (Verlet) pairs");
}

BOOST_AUTO_TEST_CASE(a_million_steps_of_an_elastic_gas_keep_the_energy) {
  // 64 undamped frictionless discs at e = 1 (a dense gas), 10^6 velocity-Verlet steps at
  // dt = 0.02 sqrt(m_min/kN): the symplectic scheme's energy error stays bounded instead of
  // drifting, below 1e-3 of the energy (measured: 2.2e-4).
  using Sim = Simulation<contact::LinearFrictionless, integrate::VelocityVerlet, cell::Fixed,
                         search::VerletList>;
  auto p = test::random_discs<false>(64, 0.2, 0.25, 9, 1.0);
  const double side = test::side_for_void_ratio(p, 1.0);
  // Spread the discs on a lattice first (random positions overlap).
  for (std::size_t k = 0; k < p.size(); ++k)
    p.s[k] = Vec2((double(k % 8) + 0.5) / 8.0, (double(k / 8) + 0.5) / 8.0);
  contact::LinearFrictionless::Params prm;
  prm.normal.zeta = 0.0;
  const double m_min = pi * 0.04;
  Sim sim(contact::LinearFrictionless(prm), cell::Fixed(test::square(side)),
          search::VerletList(0.05), std::move(p), 0.02 * std::sqrt(m_min / prm.normal.kn));
  auto energy = [&] {
    return measure::kinetic_energy(sim.particles()) + measure::normal_elastic_energy(sim);
  };
  const double e0 = energy();
  double worst = 0.0;
  int touching = 0;  // blocks that end with a pair in contact
  for (int block = 0; block < 1000; ++block) {
    sim.run(1000);
    worst = std::max(worst, std::abs(energy() - e0) / e0);
    touching += measure::normal_elastic_energy(sim) > 0.0;
  }
  BOOST_TEST_MESSAGE("10^6 steps: max relative energy error " << worst << "; " << touching
                                                              << " of 1000 blocks end in contact");
  BOOST_TEST(sim.steps() == 1'000'000u);
  BOOST_TEST(touching > 500);
  BOOST_TEST(worst < 1e-3);
}
