// Periodic cells: minimum image across plain and sheared boundaries, the affine field,
// lattice remaps and the cell equation of motion.
#define BOOST_TEST_MODULE periodic cell
#include <boost/test/unit_test.hpp>

#include <cmath>
#include <map>
#include <utility>

#include "gdem/catalogue.hpp"
#include "support.hpp"

using namespace gdem;
namespace tt = boost::test_tools;

namespace {
constexpr double round_off = 1e-10;  // relative: same contact, positions differ by a period

using Law = contact::LinearFrictional;
using ShearSim = Simulation<Law, integrate::VelocityVerlet, cell::Controlled, search::CellList>;

cell::Control flow(const Mat2& l) {
  cell::Control c;  // every component strain-controlled
  c.velocity_gradient = l;
  return c;
}

// Force on disc a of the pair (a at reduced position sa, b at r_a + d), with the given
// fluctuating velocities and spins, in cell h with velocity gradient l.
Vec2 pair_force(const Mat2& h, const Mat2& l, const Vec2& sa, const Vec2& d, const Vec2& va,
                const Vec2& vb) {
  const Vec2 ra = h * sa;
  auto p = test::discs<true>(h, {{ra, 0.3, va, 0.4}, {ra + d, 0.25, vb, -0.2}});
  ShearSim sim(Law{}, cell::Controlled(h, flow(l)), search::CellList{}, std::move(p), 1e-5);
  BOOST_REQUIRE(sim.pairs().size() == 1u);
  sim.run(3);  // the tangential spring loads from the spins and the affine slip
  BOOST_REQUIRE(sim.history()[0].u != 0.0);
  return sim.particles().f[0];
}
}  // namespace

BOOST_AUTO_TEST_CASE(contact_across_the_boundary_equals_the_same_contact_inside) {
  Mat2 l;  // a velocity gradient with every component a controlled cell allows: the affine
  l << 0.3, 0.7, 0.0, -0.2;  // term matters (its first side stays along x: no (1, 0) component)
  const Vec2 d(0.38, -0.29), va(0.1, -0.3), vb(-0.2, 0.05);
  for (double gamma : {0.0, 0.3, 0.5, -0.7, 1.0, 1.6}) {
    const Mat2 h = test::sheared(3.0, gamma);
    const Vec2 inside = pair_force(h, l, Vec2(0.4, 0.6), d, va, vb);
    BOOST_TEST(inside.norm() > 0.0);
    // Across the x faces, the (sheared) y faces, and a corner.
    for (const Vec2& sa : {Vec2(0.98, 0.6), Vec2(0.4, 0.02), Vec2(0.4, 0.97), Vec2(0.99, 0.01)}) {
      const Vec2 across = pair_force(h, l, sa, d, va, vb);
      BOOST_TEST((across - inside).norm() <= round_off * inside.norm(),
                 "gamma " << gamma << " at s = (" << sa.x() << ", " << sa.y() << ")");
    }
  }
}

BOOST_AUTO_TEST_CASE(relative_velocity_includes_the_affine_field) {
  // Two discs at rest in the fluctuating frame of a simple shear (L_xy = g): the pair
  // along the compressive direction (1, -1) approaches at -(L r).n = g a / sqrt(2).
  using Frictionless = Simulation<contact::LinearFrictionless, integrate::VelocityVerlet,
                                  cell::Controlled, search::CellList>;
  const double g = 0.5, a = 0.35, radius = 0.25;
  Mat2 l = Mat2::Zero();
  l(0, 1) = g;
  for (double gamma : {0.0, 0.9}) {
    const Mat2 h = test::sheared(3.0, gamma);
    for (const Vec2& sa : {Vec2(0.5, 0.5), Vec2(0.99, 0.01)}) {  // inside; across a corner
      const Vec2 ra = h * sa;
      auto p = test::discs<false>(h, {{ra, radius}, {ra + Vec2(a, -a), radius}});
      const double m = p.mass[0];
      Frictionless sim(contact::LinearFrictionless{}, cell::Controlled(h, flow(l)),
                       search::CellList{}, std::move(p), 1e-5);
      const double overlap = 2.0 * radius - std::sqrt(2.0) * a;
      const double rate = g * a / std::sqrt(2.0);
      const contact::LinearNormal::Params n{};
      const double fn = n.kn * overlap + 2.0 * n.zeta * std::sqrt(n.kn * 0.5 * m) * rate;
      const Vec2 expected = -fn * Vec2(1.0, -1.0) / std::sqrt(2.0);  // on disc 0, along -n
      BOOST_TEST((sim.particles().f[0] - expected).norm() <= 1e-12 * fn);
    }
  }
}

BOOST_AUTO_TEST_CASE(sheared_cell_remaps_past_half_a_period) {
  const double l0 = 4.0, g = 1.0, dt = 1e-3;
  Mat2 lg = Mat2::Zero();
  lg(0, 1) = g;
  cell::Controlled c(test::square(l0), flow(lg));
  int remaps = 0;
  for (int n = 1; n <= 2600; ++n) {
    const int k = c.predict(dt);
    c.correct(Mat2::Zero(), dt);
    remaps += k;
    const double gamma = n * dt * g;
    BOOST_TEST(c.accumulated_strain()(0, 1) == gamma, tt::tolerance(1e-9));
    // h_xy stays in [-h_xx/2, h_xx/2] and equals the strain modulo one period.
    BOOST_TEST(std::abs(c.h()(0, 1)) <= 0.5 * l0 + 1e-12);
    BOOST_TEST(c.h()(0, 1) == (gamma - remaps) * l0, tt::tolerance(1e-9));
  }
  BOOST_TEST(remaps == 3);  // at gamma = 0.5, 1.5 and 2.5
}

BOOST_AUTO_TEST_CASE(shear_through_remaps_keeps_contacts_and_springs) {
  // A dense frictional snapshot carried affinely (no dynamics: huge masses) through a remap
  // (h_xy from 0.49 past 0.5 of the cell's width): at every step, the forces, the contact set and
  // each spring change only by what one step of affine motion changes (the discs are too heavy to
  // move).
  auto p = test::random_discs<true>(300, 0.2, 0.3, 11, 0.0, 1e12);  // too heavy to move
  const double side = test::side_for_void_ratio(p, 0.25);
  Mat2 lg = Mat2::Zero();
  lg(0, 1) = 2.0;
  Law::Params prm;
  prm.tangential.mu = 1e6;  // elastic springs: u grows with the affine slip
  prm.normal.zeta = 0.0;    // no damping: forces stay those of the springs
  ShearSim sim(Law(prm), cell::Controlled(test::sheared(side, 0.49), flow(lg)), search::CellList{},
               std::move(p), 1e-5);
  auto snapshot = [&] {
    std::map<std::pair<unsigned, unsigned>, double> u;
    for (std::size_t k = 0; k < sim.pairs().size(); ++k)
      if (sim.history()[k].u != 0.0) u[{sim.pairs().i[k], sim.pairs().j[k]}] = sim.history()[k].u;
    return u;
  };
  // Contacts overlapping by more than any affine change of distance in this run (< 0.01)
  // stay closed throughout: their springs hold the whole affine slip.
  std::map<std::pair<unsigned, unsigned>, Vec2> branch0;
  const auto& rad = sim.particles().radius;
  sim.for_each_contact([&](auto i, auto j, const Vec2& r, const Vec2&) {
    if (rad[i] + rad[j] - r.norm() > 0.01) branch0[{i, j}] = r;
  });
  sim.run(5);
  int remaps_seen = 0;
  double last_hxy = sim.cell().h()(0, 1), worst_step = 0.0;
  for (int n = 0; n < 800; ++n) {
    const auto before = snapshot();
    const auto f_before = sim.particles().f;
    sim.step();
    if (sim.cell().h()(0, 1) < last_hxy) ++remaps_seen;
    last_hxy = sim.cell().h()(0, 1);
    const auto after = snapshot();
    std::size_t kept = 0;
    for (const auto& [key, u] : before) {
      const auto it = after.find(key);
      if (it == after.end()) continue;
      ++kept;
      BOOST_TEST(std::abs(it->second - u) <= 2.0 * 0.6 * 2.0 * 1e-5);  // one step of slip
    }
    BOOST_TEST(kept + 2 >= before.size());  // at most a contact or two open per step
    double worst = 0.0;
    for (std::size_t i = 0; i < f_before.size(); ++i)
      worst = std::max(worst, (sim.particles().f[i] - f_before[i]).norm());
    // kN = kT = 1e4, one step of affine motion moves a contact by < 1.2e-5 (0.12 of force),
    // but a contact that opens releases its spring, kT u with u the affine slip since it
    // closed (measured: 5.9 at most); a lost or spurious deep contact jumps by ~ kN * 0.01
    BOOST_TEST(worst < 50.0);
    worst_step = std::max(worst_step, worst);
  }
  BOOST_TEST_MESSAGE("largest change of a disc's force in one step: " << worst_step);
  BOOST_TEST(remaps_seen == 1);
  // Each spring of a contact that lasted the whole run holds the accumulated affine slip,
  // u = int (L r) . t dt ~ -gamma r_y^2 / |r| (t = n rotated by +90 degrees).
  const double gamma = sim.cell().accumulated_strain()(0, 1);
  std::size_t checked = 0;
  for (const auto& [key, u] : snapshot()) {
    if (!branch0.count(key)) continue;
    const Vec2 r = branch0[key];
    const double expected = -gamma * r.y() * r.y() / r.norm();
    if (std::abs(expected) < 1e-4) continue;
    BOOST_TEST(u == expected, tt::tolerance(0.05));
    ++checked;
  }
  BOOST_TEST(checked > 100u);
  BOOST_TEST(sim.cell().accumulated_strain()(0, 1) == 805 * 2.0 * 1e-5, tt::tolerance(1e-9));
}

BOOST_AUTO_TEST_CASE(stress_controlled_cell_expands_when_compression_exceeds_target) {
  const double l0 = 5.0, mass = 2.0, dt = 1e-3, sigma0 = 1.0;
  for (double sigma : {2.0, 0.5}) {
    cell::Controlled c(test::square(l0), cell::Control::isotropic(sigma0, mass));
    c.correct(sigma * Mat2::Identity(), dt);
    // M hddot_xx = A (sigma - sigma0) / h_xx = l0 (sigma - sigma0).
    const double expected = dt * l0 * (sigma - sigma0) / mass;
    BOOST_TEST(c.h_dot()(0, 0) == expected, tt::tolerance(1e-12));
    BOOST_TEST(c.h_dot()(1, 1) == expected, tt::tolerance(1e-12));
    BOOST_TEST(c.h_dot()(0, 1) == 0.0);
    BOOST_TEST(c.velocity_gradient()(0, 0) == expected / l0, tt::tolerance(1e-12));
  }
}

BOOST_AUTO_TEST_CASE(collapsed_or_inverted_cells_are_refused) {
  Mat2 bad;
  bad << 1.0, 2.0, 0.5, 1.0;  // det = 0
  BOOST_CHECK_THROW(cell::Fixed{bad}, std::invalid_argument);
  BOOST_CHECK_THROW(cell::Controlled(bad, cell::Control{}), std::invalid_argument);
  // Stress control without a cell mass is refused.
  BOOST_CHECK_THROW(cell::Controlled(test::square(2.0), cell::Control::isotropic(1.0, 0.0)),
                    std::invalid_argument);
}

// A controlled cell's first side lies along x and stays there (h(1, 0) = 0, L(1, 0) = 0, as in
// LAMMPS's triclinic box): the kernel leaves those components out (UpperTriangularCell). A
// cell or a control that would break it is refused; a shear through remaps and a compression
// keep it exactly.
BOOST_AUTO_TEST_CASE(a_controlled_cell_keeps_its_first_side_along_x) {
  static_assert(UpperTriangularCell<cell::Controlled> && !UpperTriangularCell<cell::Fixed>);
  Mat2 tilted = test::square(2.0);
  tilted(1, 0) = 1e-3;
  try {
    cell::Controlled c(tilted, cell::Control{});
    BOOST_ERROR("a cell with h(1, 0) != 0 was accepted");
  } catch (const std::invalid_argument& e) {
    BOOST_TEST(std::string(e.what()).find("first side must lie along x") != std::string::npos);
    BOOST_TEST(std::string(e.what()).find("h(1, 0) = 0.001") != std::string::npos, e.what());
  }
  cell::Control yx;
  yx.velocity_gradient(1, 0) = 0.1;
  cell::Control yx_stress = cell::Control::isotropic(1.0, 1.0);
  yx_stress.mode[1][0] = cell::Control::Mode::stress;
  for (const cell::Control& c : {yx, yx_stress})
    BOOST_CHECK_THROW(cell::Controlled(test::square(2.0), c), std::invalid_argument);
  cell::Controlled c(test::square(2.0), cell::Control::simple_shear(1.0, 1.0, 1.0));
  BOOST_CHECK_THROW(c.set_control(yx), std::invalid_argument);
  BOOST_TEST(c.control().velocity_gradient(1, 0) == 0.0);  // (unchanged)
  // Simple shear through remaps, then an isotropic compression, pushed by a stress: h(1, 0),
  // hdot(1, 0) and L(1, 0) stay zero, bit for bit.
  Mat2 push;
  push << 3.0, 0.4, 0.7, 2.0;
  for (int n = 0; n < 4000; ++n) {
    if (n == 2000) c.set_control(cell::Control::isotropic(1.0, 1.0));
    c.predict(1e-3);
    c.correct(push, 1e-3);
    BOOST_REQUIRE(c.h()(1, 0) == 0.0);
    BOOST_REQUIRE(c.h_dot()(1, 0) == 0.0);
    BOOST_REQUIRE(c.velocity_gradient()(1, 0) == 0.0);
  }
  BOOST_TEST(c.accumulated_strain()(0, 1) > 1.5);  // (through two remaps, at 0.5 and 1.5)
}

BOOST_AUTO_TEST_CASE(a_cell_that_inverts_mid_run_stops_it_naming_the_settings) {
  cell::Control c;
  c.velocity_gradient(1, 1) = -1e3;  // h_yy shrinks by 10 per step of 0.01: inverted at once
  cell::Controlled cell(test::square(1.0), c);
  try {
    cell.predict(0.01);
    BOOST_ERROR("an inverted cell was accepted");
  } catch (const BlowUp& e) {
    const std::string what = e.what();
    BOOST_TEST(what.find("collapsed or inverted (det h = -9") != std::string::npos, what);
    BOOST_TEST(what.find("cell.max_strain_rate") != std::string::npos, what);
  }
}

BOOST_AUTO_TEST_CASE(a_cell_too_small_for_its_discs_is_refused) {
  // Discs of diameter 1 in a cell of width 1.9: a disc would touch two images of another.
  auto p = test::discs<false>(test::square(1.9), {{Vec2(0.5, 0.5), 0.5}, {Vec2(1.4, 0.5), 0.5}});
  using Sim = Simulation<contact::LinearFrictionless, integrate::VelocityVerlet, cell::Fixed,
                         search::BruteForce>;
  BOOST_CHECK_THROW(Sim(contact::LinearFrictionless{}, cell::Fixed(test::square(1.9)),
                        search::BruteForce{}, std::move(p), 1e-4),
                    std::invalid_argument);
}
