// Neighbour searches: each one finds exactly the contacts of the brute-force reference.
#define BOOST_TEST_MODULE neighbour search
#include <boost/test/unit_test.hpp>

#include <map>
#include <random>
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
      PairList two_level;
      search::VerletList vl(0.07, 0.07), inner(0.07);  // one level; two (0.07 / 32 inside)
      vl.build(p.s, p.radius, h, verlet);
      inner.build(p.s, p.radius, h, two_level);
      const auto ref = touching(brute, p.s, p.radius, h);
      BOOST_TEST_INFO(sc.name << " seed " << seed);
      BOOST_TEST(ref.size() == brute.size());  // brute force keeps only overlapping pairs
      BOOST_TEST(ref.size() > (sc.void_ratio < 1.0 ? 600u : 5u));
      BOOST_TEST((touching(cells, p.s, p.radius, h) == ref));
      BOOST_TEST(cells.size() == brute.size());
      BOOST_TEST((touching(verlet, p.s, p.radius, h) == ref));
      BOOST_TEST(verlet.size() > brute.size());  // the skin keeps near pairs too
      BOOST_TEST((touching(two_level, p.s, p.radius, h) == ref));
      BOOST_TEST(two_level.size() <= verlet.size());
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

namespace {
// A search that lists the brute-force pairs and, from its `faulty_from`th build on, breaks
// the driver's contract on its second entry: out of order, j < i, or an image shift of 2.
enum class Fault { swapped, reversed, far_image };
struct FaultySearch {
  Fault fault;
  int faulty_from;
  mutable int built = 0;
  bool needs_rebuild(const std::vector<Vec2>&, const Mat2&) const { return true; }
  void invalidate() {}
  double skin() const { return 0.0; }
  void build(const std::vector<Vec2>& s, const std::vector<double>& radius, const Mat2& h,
             PairList& list) const {
    search::BruteForce{}.build(s, radius, h, list);
    if (++built < faulty_from) return;
    BOOST_TEST_REQUIRE(list.size() == 2u);  // (0, 1) and (1, 2)
    if (fault == Fault::swapped) {
      std::swap(list.i[0], list.i[1]);
      std::swap(list.j[0], list.j[1]);
    } else if (fault == Fault::reversed) {
      std::swap(list.i[1], list.j[1]);
    } else {
      list.shift[1] = Vec2(2.0, 0.0);
    }
  }
};
static_assert(NeighbourSearch<FaultySearch>);
}  // namespace

BOOST_AUTO_TEST_CASE(a_search_that_breaks_the_half_lists_order_is_refused_by_name) {
  // The driver checks every build of the list (README, "A neighbour search must list each
  // pair once"): at construction and at a rebuild inside a run, the error names the entry.
  using Sim =
      Simulation<contact::LinearFrictionless, integrate::VelocityVerlet, cell::Fixed, FaultySearch>;
  const auto make = [](Fault fault, int faulty_from) {
    const Mat2 h = test::square(10.0);
    auto p = test::discs<false>(
        h, {{Vec2(4.0, 5.0), 0.5}, {Vec2(4.9, 5.0), 0.5}, {Vec2(5.8, 5.0), 0.5}});
    return Sim(contact::LinearFrictionless({1e4, 0.5}), cell::Fixed(h),
               FaultySearch{fault, faulty_from}, std::move(p), 1e-4);
  };
  const auto says = [](const char* what) {
    return [what](const std::logic_error& e) {
      BOOST_TEST_MESSAGE(e.what());
      return std::string(e.what()).find(what) != std::string::npos;
    };
  };
  BOOST_CHECK_EXCEPTION(make(Fault::swapped, 1), std::logic_error,
                        says("pair 1 (0, 1) breaks the half list's order"));
  BOOST_CHECK_EXCEPTION(make(Fault::reversed, 1), std::logic_error,
                        says("pair 1 (2, 1) breaks the half list's order"));
  BOOST_CHECK_EXCEPTION(make(Fault::far_image, 1), std::logic_error,
                        says("pair 1 an image shift outside {-1, 0, 1}"));
  // A sound first build, then a faulty one during the steps: the run throws.
  auto sim = make(Fault::swapped, 3);
  BOOST_CHECK_EXCEPTION(sim.run(10), std::logic_error,
                        says("pair 1 (0, 1) breaks the half list's order"));
  BOOST_TEST(sim.search().built == 3);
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
  search::VerletList vl(skin, skin);  // one level (the inner skin's criterion is the same)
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

namespace {
// 400 discs too heavy to move in a cell sheared at `rate`: only the cell's deformation brings
// pairs together.
cell::Control shear_at(double rate) {
  cell::Control shear;
  shear.velocity_gradient(0, 1) = rate;
  return shear;
}
auto affine_shear(double rate) {
  using Sim = Simulation<contact::LinearFrictionless, integrate::VelocityVerlet, cell::Controlled,
                         search::VerletList>;
  auto p = test::random_discs<false>(400, 0.1, 0.25, 8, 0.0, 1e12);
  const double side = test::side_for_void_ratio(p, 0.5);
  return Sim(contact::LinearFrictionless{}, cell::Controlled(test::square(side), shear_at(rate)),
             search::VerletList(0.05), std::move(p), 1e-4);
}
}  // namespace

BOOST_AUTO_TEST_CASE(verlet_list_follows_a_purely_affine_shear) {
  // Only the cell's deformation brings pairs together, which the stretch term of the rebuild
  // rule must catch.
  auto sim = affine_shear(5.0);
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

namespace {
// Every pair of discs within R_i + R_j + skin, each of its 9 nearest images tried (not the
// library's minimum image), with the closest image's shift.
std::map<std::pair<std::uint32_t, std::uint32_t>, Vec2> pairs_within(
    const std::vector<Vec2>& s, const std::vector<double>& radius, const Mat2& h, double skin) {
  std::map<std::pair<std::uint32_t, std::uint32_t>, Vec2> expected;
  for (std::uint32_t i = 0; i < s.size(); ++i)
    for (std::uint32_t j = i + 1; j < s.size(); ++j) {
      const double reach = radius[i] + radius[j] + skin;
      double best = 1e300;
      Vec2 shift;
      for (int x = -1; x <= 1; ++x)
        for (int y = -1; y <= 1; ++y) {
          const Vec2 sh(x, y);
          const double d2 = (h * (s[j] - s[i] + sh)).squaredNorm();
          if (d2 < best) best = d2, shift = sh;
        }
      if (best < reach * reach) expected[{i, j}] = shift;
    }
  return expected;
}
// Whether `list` is exactly `expected`, in half-list order.
bool list_is(const PairList& list,
             const std::map<std::pair<std::uint32_t, std::uint32_t>, Vec2>& expected) {
  if (list.size() != expected.size()) return false;
  std::size_t k = 0;
  for (const auto& [ij, shift] : expected) {  // (the map's order: by i, then j)
    if (list.i[k] != ij.first || list.j[k] != ij.second || list.shift[k] != shift) return false;
    ++k;
  }
  return true;
}
}  // namespace

BOOST_AUTO_TEST_CASE(verlet_build_holds_every_pair_within_reach_plus_skin) {
  auto p = test::random_discs<false>(500, 0.1, 0.3, 17);
  const Mat2 h = test::sheared(test::side_for_void_ratio(p, 0.6), 0.3);
  const double skin = 0.08;
  PairList verlet, inner;
  search::VerletList vl(skin, skin), two(skin, 0.02);
  vl.build(p.s, p.radius, h, verlet);
  two.build(p.s, p.radius, h, inner);
  const auto expected = pairs_within(p.s, p.radius, h, skin);
  const auto thinner = pairs_within(p.s, p.radius, h, 0.02);
  BOOST_TEST(expected.size() > thinner.size() + 50u);
  BOOST_TEST(list_is(verlet, expected));
  BOOST_TEST(list_is(inner, thinner));
  BOOST_TEST(two.inner_skin() == 0.02);
  BOOST_TEST(search::VerletList(skin).inner_skin() == skin / 32);  // automatic: thinnest first
}

BOOST_AUTO_TEST_CASE(two_level_list_rebuilds_from_its_candidates_across_the_boundary) {
  // Discs moved by up to half of the candidates' margin, many of them across the periodic
  // boundary, then wrapped (as the driver does before a build): the list is rebuilt from the
  // candidates, not the cells, and is again exactly the pairs within reach + inner skin with
  // their nearest images. Then a move past the candidates' margin rebuilds them too.
  auto p = test::random_discs<false>(500, 0.1, 0.3, 23);
  const Mat2 h = test::sheared(test::side_for_void_ratio(p, 0.5), -0.2);
  const double skin = 0.2, inner = 0.02;
  for (std::size_t k = 0; k < p.size(); k += 4) p.s[k].x() = 1.0 - 1e-6 * double(k % 7);
  for (std::size_t k = 1; k < p.size(); k += 4) p.s[k].y() = 1e-6 * double(k % 5);
  search::VerletList vl(skin, inner);
  PairList list;
  vl.build(p.s, p.radius, h, list);
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Mat2 h_inv = h.inverse();
  const double margin = skin - inner;  // (no stretch: the cell is fixed)
  auto s = p.s;
  int wrapped = 0;
  for (int round = 0; round < 3; ++round) {
    for (auto& x : s) {
      const Vec2 d(u(rng), u(rng));  // |d| < sqrt(2): scaled to below margin / 2 / 3 rounds
      x += h_inv * (d * (0.49 * margin / 3.0 / std::sqrt(2.0)));
      const Vec2 w(wrap_unit(x.x()), wrap_unit(x.y()));
      wrapped += w != x;
      x = w;
    }
    BOOST_TEST_INFO("round " << round);
    BOOST_TEST(vl.needs_rebuild(s, h));  // (the inner skin's margin is long used up)
    vl.build(s, p.radius, h, list);
    BOOST_TEST(list_is(list, pairs_within(s, p.radius, h, inner)));
  }
  BOOST_TEST(wrapped > 100);
  BOOST_TEST(vl.builds() == 4u);
  BOOST_TEST(vl.candidate_builds() == 1u);
  for (auto& x : s) x += h_inv * Vec2(0.6 * margin, 0.0);  // every disc: past the margin
  for (auto& x : s) x = Vec2(wrap_unit(x.x()), wrap_unit(x.y()));
  vl.build(s, p.radius, h, list);
  BOOST_TEST(vl.candidate_builds() == 2u);
  BOOST_TEST(list_is(list, pairs_within(s, p.radius, h, inner)));
}

BOOST_AUTO_TEST_CASE(the_inner_skin_follows_the_lists_lives) {
  // The automatic inner skin under a purely affine shear (discs too heavy to move), whose
  // lists live in proportion to the inner skin over the shear rate: thinnest (skin / 32) at
  // first; at a fast rate, where they live a few steps, it doubles after each build up to the
  // whole skin; at a rate 10 times slower they live long, and it halves again.
  auto sim = affine_shear(5.0);
  BOOST_TEST(sim.search().inner_skin() == 0.05 / 32);
  sim.run(600);
  BOOST_TEST(sim.search().inner_skin() == 0.05);
  const std::size_t builds = sim.search().builds();
  BOOST_TEST(builds > 4u);
  sim.cell().set_control(shear_at(0.5));
  sim.run(4000);
  BOOST_TEST_MESSAGE("fast: " << builds
                              << " builds in 600 steps; slow: " << sim.search().builds() - builds
                              << " in 4000, inner skin then " << sim.search().inner_skin());
  BOOST_TEST(sim.search().inner_skin() < 0.05);
  BOOST_TEST(sim.search().candidate_builds() < sim.search().builds());
}
