// Neighbour searches: each one finds exactly the contacts of the brute-force reference.
#define BOOST_TEST_MODULE neighbour search
#include <boost/test/unit_test.hpp>

#include <map>
#include <tuple>
#include <vector>

#include "gdem/catalogue.hpp"
#include "gdem/core/minimum_image.hpp"
#include "support.hpp"

using namespace gdem;

namespace {
using Entry = std::tuple<std::uint32_t, std::uint32_t, double, double>;

// The overlapping pairs of a list (i, j, image shift), in list order.
std::vector<Entry> touching(const PairList& l, const std::vector<Vec2>& s,
                            const std::vector<double>& radius, const Mat2& h) {
  std::vector<Entry> out;
  for (std::size_t k = 0; k < l.size(); ++k) {
    const auto i = l.i[k], j = l.j[k];
    const double reach = radius[i] + radius[j];
    if ((h * (s[j] - s[i] + l.shift[k])).squaredNorm() < reach * reach)
      out.emplace_back(i, j, l.shift[k].x(), l.shift[k].y());
  }
  return out;
}

struct Scene {
  const char* name;
  double void_ratio;
  double gamma;
};
}  // namespace

BOOST_AUTO_TEST_CASE(every_search_finds_the_brute_force_contacts_in_skewed_cells) {
  const Scene scenes[] = {{"dense square", 0.15, 0.0},      {"dense sheared", 0.2, 0.35},
                          {"dense skewed back", 0.2, -0.5}, {"dense very skewed", 0.2, 1.3},
                          {"dilute sheared", 3.0, 0.45},    {"dilute square", 8.0, 0.0}};
  for (const auto& sc : scenes) {
    for (std::uint64_t seed : {1u, 2u, 3u}) {
      auto p = test::random_discs<false>(600, 0.1, 0.3, seed);  // size ratio 3
      const Mat2 h = test::sheared(test::side_for_void_ratio(p, sc.void_ratio), sc.gamma);
      PairList brute, cells, verlet;
      search::BruteForce{}.build(p.s, p.radius, h, brute);
      search::CellList{}.build(p.s, p.radius, h, cells);
      search::VerletList vl(0.07);
      vl.build(p.s, p.radius, h, verlet);
      const auto ref = touching(brute, p.s, p.radius, h);
      BOOST_TEST_INFO(sc.name << " seed " << seed);
      BOOST_TEST(ref.size() == brute.size());  // brute force keeps only overlapping pairs
      BOOST_TEST(ref.size() > (sc.void_ratio < 1.0 ? 600u : 5u));
      BOOST_TEST((touching(cells, p.s, p.radius, h) == ref));
      BOOST_TEST(cells.size() == brute.size());
      BOOST_TEST((touching(verlet, p.s, p.radius, h) == ref));
      BOOST_TEST(verlet.size() > brute.size());  // the skin keeps near pairs too
    }
  }
}

namespace {
// Whether the touching pairs of `sim`'s list are exactly the brute-force contacts of its
// current positions.
template <class Sim>
bool list_has_every_contact(const Sim& sim) {
  auto s = sim.particles().s;
  for (auto& x : s) x = Vec2(wrap_unit(x.x()), wrap_unit(x.y()));
  PairList brute;
  search::BruteForce{}.build(s, sim.particles().radius, sim.cell().h(), brute);
  std::vector<std::pair<std::uint32_t, std::uint32_t>> want, got;
  for (std::size_t k = 0; k < brute.size(); ++k) want.emplace_back(brute.i[k], brute.j[k]);
  for (const auto& e :
       touching(sim.pairs(), sim.particles().s, sim.particles().radius, sim.cell().h()))
    got.emplace_back(std::get<0>(e), std::get<1>(e));
  return got == want;
}
}  // namespace

BOOST_AUTO_TEST_CASE(verlet_list_never_misses_a_contact_while_the_cell_shears) {
  // A sheared, agitated gas: at every step the list's touching pairs are the brute-force
  // contacts of the current positions, and the list is rebuilt only now and then.
  using Sim = Simulation<contact::LinearFrictionless, integrate::VelocityVerlet, cell::Controlled,
                         search::VerletList>;
  auto p = test::random_discs<false>(400, 0.1, 0.25, 5, 2.0);
  const double side = test::side_for_void_ratio(p, 0.4);
  cell::Control shear;
  shear.velocity_gradient(0, 1) = 3.0;   // fast shear: several remaps in the run
  shear.velocity_gradient(1, 1) = -0.2;  // and a slow compression
  Sim sim(contact::LinearFrictionless{}, cell::Controlled(test::square(side), shear),
          search::VerletList(0.05), std::move(p), 2e-4);
  std::size_t contacts = 0;
  int bad = 0;
  for (int n = 0; n < 1500; ++n) {
    sim.step();
    bad += !list_has_every_contact(sim);
    contacts += sim.pairs().size();
  }
  BOOST_TEST(bad == 0);
  BOOST_TEST(contacts > 1500u * 100u);
  BOOST_TEST(sim.cell().accumulated_strain()(0, 1) > 0.5);
  BOOST_TEST(sim.search().builds() < 1500u / 4u);
  BOOST_TEST(sim.search().builds() > 5u);
}

BOOST_AUTO_TEST_CASE(verlet_list_refuses_a_zero_skin) {
  BOOST_CHECK_THROW(search::VerletList(0.0), std::invalid_argument);
}

BOOST_AUTO_TEST_CASE(verlet_list_rebuilds_exactly_at_its_criterion) {
  // 2 max |h ds| + ||h h_build^-1 - I||_F (2 R_max + skin) >= skin, met from below and above
  // by one disc's displacement, by a stretch of the cell, and by both together.
  const double skin = 0.1, side = 10.0, r_max = 0.5, tight = 1e-9;
  const std::vector<Vec2> s0 = {{0.1, 0.1}, {0.3, 0.7}, {0.8, 0.4}};
  const std::vector<double> radius = {0.3, r_max, 0.4};
  const Mat2 h = test::square(side);
  search::VerletList vl(skin);
  PairList list;
  vl.build(s0, radius, h, list);
  BOOST_TEST(!vl.needs_rebuild(s0, h));
  auto moved = [&](double distance) {  // disc 1 moved by `distance` along a diagonal
    auto s = s0;
    s[1] += Vec2(0.6, 0.8) * (distance / side);
    return s;
  };
  BOOST_TEST(!vl.needs_rebuild(moved(0.5 * skin * (1 - tight)), h));
  BOOST_TEST(vl.needs_rebuild(moved(0.5 * skin * (1 + tight)), h));
  // the same test for a range of discs (one thread's waves): only a range holding disc 1
  BOOST_TEST(vl.needs_rebuild(moved(0.5 * skin * (1 + tight)), h, 1, 2));
  BOOST_TEST(vl.needs_rebuild(moved(0.5 * skin * (1 + tight)), h, 0, 3));
  BOOST_TEST(!vl.needs_rebuild(moved(0.5 * skin * (1 + tight)), h, 0, 1));
  BOOST_TEST(!vl.needs_rebuild(moved(0.5 * skin * (1 + tight)), h, 2, 3));
  BOOST_TEST(!vl.needs_rebuild(moved(0.5 * skin * (1 - tight)), h, 1, 2));
  // a stretch eps along x: ||h' h^-1 - I||_F = eps
  const double eps = skin / (2 * r_max + skin);
  auto stretched = [&](double e) {
    Mat2 g = h;
    g(0, 0) *= 1 + e;
    return g;
  };
  BOOST_TEST(!vl.needs_rebuild(s0, stretched(eps * (1 - tight))));
  BOOST_TEST(vl.needs_rebuild(s0, stretched(eps * (1 + tight))));
  BOOST_TEST(vl.needs_rebuild(s0, stretched(2 * eps)));        // (no margin left at all)
  BOOST_TEST(vl.needs_rebuild(s0, stretched(2 * eps), 0, 0));  // (for every range)
  // half the margin used by each: disc 1 moved along y, which the stretch leaves alone
  auto s = s0;
  s[1].y() += 0.25 * skin * (1 - tight) / side;
  BOOST_TEST(!vl.needs_rebuild(s, stretched(0.5 * eps)));
  s[1].y() = s0[1].y() + 0.25 * skin * (1 + tight) / side;
  BOOST_TEST(vl.needs_rebuild(s, stretched(0.5 * eps)));
  vl.invalidate();
  BOOST_TEST(vl.needs_rebuild(s0, h));
  BOOST_TEST(vl.needs_rebuild(s0, h, 0, 0));
}

BOOST_AUTO_TEST_CASE(verlet_list_follows_a_purely_affine_shear) {
  // Discs too heavy to move: only the cell's deformation brings pairs together, which the
  // stretch term of the rebuild rule must catch.
  using Sim = Simulation<contact::LinearFrictionless, integrate::VelocityVerlet, cell::Controlled,
                         search::VerletList>;
  auto p = test::random_discs<false>(400, 0.1, 0.25, 8, 0.0, 1e12);
  const double side = test::side_for_void_ratio(p, 0.5);
  cell::Control shear;
  shear.velocity_gradient(0, 1) = 5.0;
  Sim sim(contact::LinearFrictionless{}, cell::Controlled(test::square(side), shear),
          search::VerletList(0.05), std::move(p), 1e-4);
  int bad = 0;
  for (int n = 0; n < 2000; ++n) {
    sim.step();
    bad += !list_has_every_contact(sim);
  }
  BOOST_TEST(bad == 0);
  BOOST_TEST(sim.cell().accumulated_strain()(0, 1) > 0.9);
  BOOST_TEST(sim.search().builds() > 10u);
}

BOOST_AUTO_TEST_CASE(verlet_list_follows_a_fast_gas_in_a_fixed_cell) {
  using Sim = Simulation<contact::LinearFrictionless, integrate::VelocityVerlet, cell::Fixed,
                         search::VerletList>;
  auto p = test::random_discs<false>(300, 0.1, 0.25, 12, 20.0);
  const double side = test::side_for_void_ratio(p, 1.0);
  Sim sim(contact::LinearFrictionless{}, cell::Fixed(test::square(side)), search::VerletList(0.04),
          std::move(p), 1e-4);
  int bad = 0;
  for (int n = 0; n < 2000; ++n) {
    sim.step();
    bad += !list_has_every_contact(sim);
  }
  BOOST_TEST(bad == 0);
  BOOST_TEST(sim.search().builds() > 20u);
}

BOOST_AUTO_TEST_CASE(cell_list_is_exact_with_one_or_two_bins_per_direction) {
  // Cells only 1 or 2 interaction ranges wide, sheared: each bin must be visited once.
  for (double side : {1.2, 1.6, 2.3}) {
    for (double gamma : {0.0, 0.4}) {
      auto p = test::random_discs<false>(30, 0.1, 0.25, 21, 0.0);
      const Mat2 h = test::sheared(side, gamma);
      PairList brute, cells;
      search::BruteForce{}.build(p.s, p.radius, h, brute);
      search::CellList{}.build(p.s, p.radius, h, cells);
      BOOST_TEST_INFO("side " << side << " gamma " << gamma);
      BOOST_TEST(brute.size() > 0u);
      BOOST_TEST((touching(cells, p.s, p.radius, h) == touching(brute, p.s, p.radius, h)));
      BOOST_TEST(cells.size() == brute.size());
    }
  }
}

BOOST_AUTO_TEST_CASE(verlet_build_holds_every_pair_within_reach_plus_skin) {
  auto p = test::random_discs<false>(500, 0.1, 0.3, 17);
  const Mat2 h = test::sheared(test::side_for_void_ratio(p, 0.6), 0.3);
  const double skin = 0.08;
  PairList verlet;
  search::VerletList vl(skin);
  vl.build(p.s, p.radius, h, verlet);
  // The reference: every pair, each of its 9 nearest images tried (not the library's
  // minimum image), kept with the closest image's shift if that is within reach + skin.
  std::map<std::pair<std::uint32_t, std::uint32_t>, Vec2> expected;
  for (std::uint32_t i = 0; i < p.size(); ++i)
    for (std::uint32_t j = i + 1; j < p.size(); ++j) {
      const double reach = p.radius[i] + p.radius[j] + skin;
      double best = 1e300;
      Vec2 shift;
      for (int x = -1; x <= 1; ++x)
        for (int y = -1; y <= 1; ++y) {
          const Vec2 sh(x, y);
          const double d2 = (h * (p.s[j] - p.s[i] + sh)).squaredNorm();
          if (d2 < best) best = d2, shift = sh;
        }
      if (best < reach * reach) expected[{i, j}] = shift;
    }
  BOOST_TEST(verlet.size() == expected.size());
  for (std::size_t k = 0; k < verlet.size(); ++k) {
    const auto it = expected.find({verlet.i[k], verlet.j[k]});
    BOOST_TEST_REQUIRE((it != expected.end()));
    BOOST_TEST((verlet.shift[k] == it->second));
  }
}

namespace {
// A user's search that finds the right pairs but lists them in the wrong order (as j, i, or
// from the last disc down): the driver must refuse it, not evaluate windows of wrong discs.
template <bool Swapped>
struct MisorderedSearch {
  search::CellList cells{0.0};
  bool needs_rebuild(const std::vector<Vec2>& s, const Mat2& h) const {
    return cells.needs_rebuild(s, h);
  }
  void invalidate() {}
  double skin() const { return 0.0; }
  void build(const std::vector<Vec2>& s, const std::vector<double>& radius, const Mat2& h,
             PairList& list) {
    PairList found;
    cells.build(s, radius, h, found);
    list.clear();
    for (std::size_t k = found.size(); k-- > 0;)
      if constexpr (Swapped)
        list.push(found.j[k], found.i[k], -found.shift[k]);
      else
        list.push(found.i[k], found.j[k], found.shift[k]);
  }
};
static_assert(NeighbourSearch<MisorderedSearch<false>>);

template <bool Swapped>
void refuses_misordered_list() {
  auto p = test::random_discs<true>(200, 0.4, 0.6, 3, 0.0);
  const Mat2 h = test::square(std::sqrt(200 * pi * 0.25 * 1.04 / 0.85));
  try {
    Simulation<contact::LinearFrictional, integrate::VelocityVerlet, cell::Fixed,
               MisorderedSearch<Swapped>>
        sim(contact::LinearFrictional{}, cell::Fixed(h), MisorderedSearch<Swapped>{}, std::move(p),
            1e-4);
    BOOST_FAIL("a misordered pair list was accepted");
  } catch (const std::logic_error& e) {
    BOOST_TEST_MESSAGE(e.what());
    BOOST_TEST(std::string(e.what()).find("breaks the half list's order") != std::string::npos);
  }
}
}  // namespace

BOOST_AUTO_TEST_CASE(the_driver_refuses_a_search_whose_list_is_out_of_order) {
  refuses_misordered_list<false>();  // sorted downwards
  refuses_misordered_list<true>();   // i > j
}
