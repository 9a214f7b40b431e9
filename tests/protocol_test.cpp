// Protocols: strict parsing with errors that name the JSON path, exact state files, and
// exact carry-over of the state between compiled configurations.
#define BOOST_TEST_MODULE protocol
#include <boost/test/unit_test.hpp>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include "gdem/catalogue.hpp"
#include "gdem/protocol/protocol.hpp"
#include "gdem/protocol/run_directory.hpp"
#include "gdem/protocol/runner.hpp"
#include "gdem/protocol/state.hpp"
#include "gdem/protocol/state_file.hpp"
#include "support.hpp"

using namespace gdem;
using nlohmann::json;

namespace {
json minimal() {
  return json::parse(R"({"particles": {"count": 64}, "stages": [{"type": "lattice"},
      {"type": "shake", "diameters": 2}, {"type": "compress", "mu": 0.3}]})");
}

// The error of parsing `doc`: its path and message (empty if it parses).
std::pair<std::string, std::string> error_of(const json& doc) {
  try {
    protocol::parse_protocol(doc, ".");
  } catch (const io::InputError& e) {
    return {e.path(), e.what()};
  }
  return {};
}
}  // namespace

BOOST_AUTO_TEST_CASE(a_valid_protocol_parses_with_its_defaults) {
  const auto p = protocol::parse_protocol(minimal(), ".");
  BOOST_TEST(p.particles.count == 64u);
  BOOST_TEST(p.stages.size() == 3u);
  BOOST_TEST(std::get<protocol::CompressStage>(p.stages[2].spec).mu == 0.3);
  BOOST_TEST(std::get<protocol::CompressStage>(p.stages[2].spec).sigma0 == 1.0);
  BOOST_TEST(std::get<protocol::ShakeStage>(p.stages[1].spec).diameters == 2.0);
  BOOST_TEST(p.model.kn() == 1e4);
  BOOST_TEST(p.inner_skin == 0.0);  // (automatic)
  auto doc = minimal();
  doc["neighbour_search"] = {{"type", "verlet"}, {"skin", 0.04}, {"inner_skin", 0.01}};
  BOOST_TEST(protocol::parse_protocol(doc, ".").inner_skin == 0.01);
  // a save stage's defaults name files of their own, not the run's outputs
  doc = minimal();
  doc["stages"].push_back({{"type", "save"}});
  doc["stages"].push_back({{"type", "save"}, {"format", "lammps"}});
  const auto saves = protocol::parse_protocol(doc, ".").stages;
  BOOST_TEST(std::get<protocol::SaveStage>(saves[3].spec).file == "saved.json");
  BOOST_TEST(std::get<protocol::SaveStage>(saves[4].spec).file == "state.data");
}

BOOST_AUTO_TEST_CASE(unknown_keys_are_errors_naming_their_path) {
  auto doc = minimal();
  doc["stages"][1]["diameterz"] = 3;
  const auto [path, what] = error_of(doc);
  BOOST_TEST(path == "$.stages[1].diameterz");
  BOOST_TEST(what.find("unknown key") != std::string::npos);
  doc = minimal();
  doc["modle"] = json::object();
  BOOST_TEST(error_of(doc).first == "$.modle");
}

BOOST_AUTO_TEST_CASE(bad_values_are_errors_naming_path_and_value) {
  struct Case {
    const char* pointer;
    json value;
    const char* path;
    const char* says;
  };
  const Case cases[] = {
      {"/stages/2/mu", -1, "$.stages[2].mu", "-1"},
      {"/model/kappa", 0, "$.model.kappa", "must be > 0"},
      {"/model/kappa", "big", "$.model.kappa", "expected a number, got \"big\""},
      {"/model/zeta", 1.5, "$.model.zeta", "must be <="},
      {"/particles/count", 63, "$.particles.count", "perfect square"},
      {"/particles/diameter_min", -0.1, "$.particles.diameter_min", "must be > 0"},
      {"/integrator", "rk4", "$.integrator", "must be one of"},
      {"/dt_factor", 2.0, "$.dt_factor", "must be <= 1"},
      {"/dt_factor", 0.5, "$.dt_factor", "past the stability limit"},
      {"/particles/count", 4, "$.particles.count", "too small"},
      {"/neighbour_search/skin", 3.0, "$.neighbour_search.skin", "use a smaller skin"},
      {"/stages/1/type", "wiggle", "$.stages[1].type", "must be one of"},
      {"/stages", json::array(), "$.stages", "no stages"},
      {"/stages/1/name", "a/b", "$.stages[1].name", "must be letters"},
      {"/stages/1/name", "..", "$.stages[1].name", "must be letters"},
      {"/neighbour_search/inner_skin", 0.05, "$.neighbour_search.inner_skin", "must be <= 0.025"},
      {"/neighbour_search/inner_skin", 0, "$.neighbour_search.inner_skin", "must be > 0"},
      {"/stages/1",
       {{"type", "save"}, {"file", "state.json"}},
       "$.stages[1].file",
       "other than the run's own outputs"},
      {"/stages/1/energy", 20, "$.stages[1].energy", "must be below max_kinetic_energy (10)"},
      {"/stages/1/name", std::string(129, 'a'), "$.stages[1].name", "(at most 128)"},
      {"/model", {{"kappa", 1e300}, {"sigma0", 1e300}}, "$.model.kappa", "not a usable number"},
      {"/particles", {{"after", ".."}}, "$.particles.after", "must name a sibling run"},
      {"/neighbour_search",
       {{"type", "cell"}, {"skin", 0.04}},
       "$.neighbour_search.skin",
       "a cell search, rebuilt every step, has no skin"},
  };
  for (const auto& c : cases) {
    auto doc = minimal();
    doc[json::json_pointer(c.pointer)] = c.value;
    const auto [path, what] = error_of(doc);
    BOOST_TEST(path == c.path, c.pointer);
    BOOST_TEST(what.find(c.says) != std::string::npos, c.pointer << ": " << what);
  }
  auto cell = minimal();  // (a cell search counts no skin)
  cell["neighbour_search"] = {{"type", "cell"}};
  BOOST_TEST(protocol::parse_protocol(cell, ".").skin == 0.0);
}

BOOST_AUTO_TEST_CASE(a_time_step_past_each_integrators_limit_is_refused_with_the_limit) {
  // The limit is the integrator's dense-packing bound at the most damped stage (the
  // compression here: zeta 0.95); 1 % below it parses, 1 % above it is refused with a message
  // naming the integrator, the limit and a suggested value, unless allow_unstable_dt is set.
  struct Case {
    const char* name;
    double limit;
  };
  const Case cases[] = {
      {"gear3", integrate::max_dt_factor<integrate::Gear3>(0.95)},
      {"velocity_verlet", integrate::max_dt_factor<integrate::VelocityVerlet>(0.95)},
      {"symplectic_euler", integrate::max_dt_factor<integrate::SymplecticEuler>(0.95)},
  };
  for (const auto& c : cases) {
    auto doc = minimal();
    doc["integrator"] = c.name;
    doc["stages"][2]["zeta"] = 0.95;
    doc["dt_factor"] = 0.99 * c.limit;
    BOOST_TEST(error_of(doc).first.empty(), c.name);
    doc["dt_factor"] = 1.01 * c.limit;
    const auto [path, what] = error_of(doc);
    BOOST_TEST(path == "$.dt_factor", c.name);
    std::ostringstream limit, half;
    limit << c.limit;
    half << 0.5 * c.limit;
    for (const std::string& part :
         {std::string("stability limit of ") + c.name, std::string("zeta = 0.95"),
          "about " + limit.str(), "use at most " + half.str(), std::string("allow_unstable_dt")})
      BOOST_TEST(what.find(part) != std::string::npos, c.name << ": " << what);
    doc["allow_unstable_dt"] = true;
    BOOST_TEST(error_of(doc).first.empty(), c.name);
  }
}

BOOST_AUTO_TEST_CASE(contradictory_stages_are_refused) {
  auto doc = minimal();
  doc["stages"][1] = {{"type", "lattice"}};  // a second lattice
  BOOST_TEST(error_of(doc).first == "$.stages[1].type");
  doc = minimal();
  doc["stages"].erase(0);  // no lattice and no state to start from
  BOOST_TEST(error_of(doc).first == "$.stages[0].type");
  doc = minimal();
  doc["particles"] = {{"from", "x.json"}};  // a state and a lattice
  BOOST_TEST(error_of(doc).first == "$.stages[0].type");
  doc = minimal();
  doc["particles"] = {{"from", "x.json"}, {"after", "run"}};
  BOOST_TEST(error_of(doc).first == "$.particles.after");
}

BOOST_AUTO_TEST_CASE(state_file_round_trips_exactly) {
  protocol::State st;
  st.density = 1.3;
  st.time = 12.345678901234567;
  st.h << 10.1, 0.3333333333333333, 0.0, 9.7;
  st.h_dot << 0.0, 1e-3, 0.0, -2.5e-7;
  auto p = test::random_discs<true>(50, 0.1, 0.3, 4, 1.0);
  st.radius = p.radius;
  st.s = p.s;
  st.v = p.v;
  st.omega = p.angular.omega;
  st.springs = {{0, 3, 1.0 / 3.0}, {0, 7, -2e-9}, {4, 5, 0.1}};
  const auto back = protocol::state_from_json(json::parse(protocol::to_json(st).dump()), "$");
  BOOST_TEST(back.density == st.density);
  BOOST_TEST(back.time == st.time);
  BOOST_TEST((back.h == st.h));
  BOOST_TEST((back.h_dot == st.h_dot));
  BOOST_TEST(back.radius == st.radius);
  BOOST_TEST((back.s == st.s));
  BOOST_TEST((back.v == st.v));
  BOOST_TEST(back.omega == st.omega);
  BOOST_REQUIRE(back.springs.size() == 3u);
  BOOST_TEST(back.springs[0].u == 1.0 / 3.0);
  BOOST_TEST(back.springs[2].i == 4u);
  // reduced positions outside the cell are periodic images: read wrapped into [0,1)
  auto doc = protocol::to_json(st);
  doc["discs"]["s"][0] = {1.25, -0.5};
  doc["discs"]["s"][1] = {-3.0, 2.0 + 0.375};
  const auto wrapped = protocol::state_from_json(doc, "$");
  BOOST_TEST((wrapped.s[0] == Vec2(0.25, 0.5)));
  BOOST_TEST((wrapped.s[1] == Vec2(0.0, 0.375)));
  BOOST_TEST((wrapped.s[2] == st.s[2]));
  // a state at rest may leave out its zero rates, velocities, spins and springs
  doc = protocol::to_json(st);
  for (const char* key : {"h_dot", "springs"}) doc.erase(key);
  doc["discs"].erase("v");
  doc["discs"].erase("omega");
  const auto rest = protocol::state_from_json(doc, "$");
  BOOST_TEST(rest.size() == st.size());
  BOOST_TEST(rest.h_dot.isZero(0.0));
  BOOST_TEST(rest.springs.empty());
  for (std::size_t i = 0; i < rest.size(); ++i) {
    BOOST_TEST((rest.v[i] == Vec2::Zero()));
    BOOST_TEST(rest.omega[i] == 0.0);
    BOOST_TEST((rest.s[i] == st.s[i]));
  }
}

BOOST_AUTO_TEST_CASE(bad_state_files_are_errors_naming_their_path) {
  protocol::State st;
  st.radius = {0.1, 0.2};
  st.s = {Vec2(0.1, 0.1), Vec2(0.5, 0.5)};
  st.v = {Vec2::Zero(), Vec2::Zero()};
  st.omega = {0.0, 0.0};
  auto doc = protocol::to_json(st);
  doc["discs"]["radius"][1] = -0.2;
  try {
    protocol::state_from_json(doc, "$");
    BOOST_FAIL("a negative radius was accepted");
  } catch (const io::InputError& e) {
    BOOST_TEST(e.path() == "$.discs.radius[1]");
  }
  doc = protocol::to_json(st);
  doc["springs"] = json::parse("[[1, 0, 0.5]]");  // i > j
  BOOST_CHECK_THROW(protocol::state_from_json(doc, "$"), io::InputError);
  doc = protocol::to_json(st);
  doc["discs"]["s"].erase(1);  // lengths differ
  BOOST_CHECK_THROW(protocol::state_from_json(doc, "$"), io::InputError);
  doc = protocol::to_json(st);
  doc["h"] = json::parse("[[1, 0], [0, -1]]");  // inverted cell
  BOOST_CHECK_THROW(protocol::state_from_json(doc, "$"), io::InputError);
  doc["h"] = json::parse("[[1e300, 0], [0, 1e300]]");  // its area past any double
  BOOST_CHECK_THROW(protocol::state_from_json(doc, "$"), io::InputError);
  doc = protocol::to_json(st);
  doc["discs"]["s"][0] = json::parse("[-0.5, 0.5]");  // disc 1's place, one cell over
  try {
    protocol::state_from_json(doc, "$");
    BOOST_FAIL("two discs at one place were accepted");
  } catch (const io::InputError& e) {
    BOOST_TEST(e.path() == "$.discs.s");
    BOOST_TEST(std::string(e.what()).find("discs 0 and 1") != std::string::npos, e.what());
  }
}

namespace {
using Compressing =
    Simulation<contact::LinearFrictional, integrate::Gear3, cell::Controlled, search::VerletList>;

// What a capture was taken from: the discs, and each touching pair's spring.
struct Original {
  Particles<true> discs;
  std::map<std::pair<std::size_t, std::size_t>, double> springs;
};
// n random discs, 300 steps of a frictional compression (springs build up), captured (and,
// where asked, what it was captured from).
protocol::State compressed_frictional(std::size_t n, unsigned seed, Original* original = nullptr) {
  auto p = test::random_discs<true>(n, 0.2, 0.3, seed, 0.5);
  const double side = test::side_for_void_ratio(p, 0.3);
  Compressing a(contact::LinearFrictional{},
                cell::Controlled(test::square(side), cell::Control::isotropic(1.0, 10.0)),
                search::VerletList(0.05), std::move(p), 1e-5);
  a.run(300);
  protocol::State st;
  st.radius = a.particles().radius;
  st.s.resize(st.radius.size());
  st.v.resize(st.radius.size());
  st.omega.resize(st.radius.size());
  protocol::capture(a, st);
  if (original) {
    original->discs = a.particles();
    for (std::size_t k = 0; k < a.pairs().size(); ++k)
      if (a.history()[k].u != 0.0)
        original->springs[{a.pairs().i[k], a.pairs().j[k]}] = a.history()[k].u;
  }
  return st;
}
}  // namespace

BOOST_AUTO_TEST_CASE(switching_configuration_carries_the_state_exactly) {
  // A frictional assembly in a controlled cell is captured, then rebuilt as a fresh
  // simulation of another configuration (a fixed cell) from the state: same springs,
  // hence the same forces to the last bit.
  using A = Compressing;
  using B =
      Simulation<contact::LinearFrictional, integrate::Gear3, cell::Fixed, search::VerletList>;
  Original original;
  const protocol::State st = compressed_frictional(200, 9, &original);
  BOOST_TEST(st.springs.size() > 50u);
  const auto st2 = protocol::state_from_json(json::parse(protocol::to_json(st).dump()), "$");
  B b(contact::LinearFrictional{}, cell::Fixed(st2.h), search::VerletList(0.05),
      protocol::to_particles<true>(st2), 1e-5);
  protocol::load_springs(b, st2);
  protocol::State st3 = st2;
  protocol::capture(b, st3);
  BOOST_TEST(st3.springs.size() == st.springs.size());
  for (std::size_t k = 0; k < st.springs.size(); ++k)
    BOOST_TEST(st3.springs[k].u == st.springs[k].u);
  // Forces from the springs: recompute a's forces at the same wrapped state for comparison.
  A a2(contact::LinearFrictional{}, cell::Controlled(st2.h, cell::Control::isotropic(1.0, 10.0)),
       search::VerletList(0.05), protocol::to_particles<true>(st2), 1e-5);
  protocol::load_springs(a2, st2);
  double worst = 0.0;
  for (std::size_t i = 0; i < st.size(); ++i)
    worst = std::max(worst, (a2.particles().f[i] - b.particles().f[i]).norm());
  BOOST_TEST(worst == 0.0);
  // And against the original simulation (not its forces: its cell was moving, and its
  // dashpots saw the affine velocity): the same positions (wrapped), velocities and spins,
  // and the same spring on every pair.
  const auto& o = original.discs;
  for (std::size_t i = 0; i < st.size(); ++i) {
    BOOST_TEST_REQUIRE(b.particles().s[i].x() == wrap_unit(o.s[i].x()));
    BOOST_TEST_REQUIRE(b.particles().s[i].y() == wrap_unit(o.s[i].y()));
    BOOST_TEST_REQUIRE((b.particles().v[i] == o.v[i]));
    BOOST_TEST_REQUIRE(b.particles().angular.omega[i] == o.angular.omega[i]);
  }
  std::size_t springs = 0;
  for (std::size_t k = 0; k < b.pairs().size(); ++k) {
    const auto it = original.springs.find({b.pairs().i[k], b.pairs().j[k]});
    const double u = it == original.springs.end() ? 0.0 : it->second;
    BOOST_TEST_REQUIRE(b.history()[k].u == u);
    springs += u != 0.0;
  }
  BOOST_TEST(springs == original.springs.size());
}

BOOST_AUTO_TEST_CASE(spatial_order_renumbers_discs_and_springs_together) {
  // A frictional sample with springs (random disc order) put in spatial order: disc k of the
  // sorted state feels the force disc perm[k] felt (same springs, other sum order); list
  // neighbours are near in memory; sorting the sorted state changes nothing.
  using A = Compressing;
  auto build = [&](const protocol::State& st) {
    A a(contact::LinearFrictional{}, cell::Controlled(st.h, cell::Control::isotropic(1.0, 10.0)),
        search::VerletList(0.05), protocol::to_particles<true>(st), 1e-5);
    protocol::load_springs(a, st);
    return a;
  };
  const protocol::State st = compressed_frictional(400, 5);
  BOOST_TEST_REQUIRE(st.springs.size() > 100u);
  const auto perm = protocol::spatial_order(st);
  const auto sorted = protocol::renumbered(st, perm);
  BOOST_TEST(sorted.springs.size() == st.springs.size());
  const A before = build(st), after = build(sorted);
  double worst = 0.0, scale = 0.0;
  for (std::size_t k = 0; k < st.size(); ++k) {
    BOOST_TEST_REQUIRE(sorted.radius[k] == st.radius[perm[k]]);
    worst = std::max(worst, (after.particles().f[k] - before.particles().f[perm[k]]).norm());
    worst = std::max(worst, std::abs(after.particles().angular.torque[k] -
                                     before.particles().angular.torque[perm[k]]));
    scale = std::max(scale, before.particles().f[perm[k]].norm());
  }
  BOOST_TEST(scale > 0.1);
  BOOST_TEST(worst < 1e-12 * scale);
  auto spread = [](const auto& pairs) {
    double s = 0.0;
    for (std::size_t k = 0; k < pairs.size(); ++k) s += double(pairs.j[k] - pairs.i[k]);
    return s / double(pairs.size());
  };
  BOOST_TEST_MESSAGE("mean j - i of the list: " << spread(before.pairs()) << " -> "
                                                << spread(after.pairs()));
  BOOST_TEST(spread(after.pairs()) < 0.25 * spread(before.pairs()));
  const auto again = protocol::spatial_order(sorted);
  for (std::size_t k = 0; k < again.size(); ++k) BOOST_TEST_REQUIRE(again[k] == k);
  BOOST_CHECK_THROW(protocol::renumbered(st, {0, 1}), std::invalid_argument);
  auto twice = perm;
  twice[1] = twice[0];
  BOOST_CHECK_THROW(protocol::renumbered(st, twice), std::invalid_argument);
  // Degenerate sizes keep the order (one row and one column; no overflow): zero radii (no
  // mean diameter) and discs far larger than the cell.
  for (double r : {0.0, 1e6}) {
    protocol::State odd = st;
    std::fill(odd.radius.begin(), odd.radius.end(), r);
    const auto one_cell = protocol::spatial_order(odd);
    for (std::size_t k = 0; k < one_cell.size(); ++k) BOOST_TEST_REQUIRE(one_cell[k] == k);
  }
}

BOOST_AUTO_TEST_CASE(spatial_order_of_a_large_sample_is_idempotent) {
  // From gdem::large_sample discs on the rows are shorter (row_height): the sort must
  // still be a permutation that leaves its own result in place, and keep neighbours near.
  const int side = 190;  // (36100 discs, a jittered lattice in random order)
  BOOST_TEST_REQUIRE(std::size_t(side * side) >= gdem::large_sample);
  BOOST_TEST(protocol::row_height(std::size_t(side * side)) < protocol::row_height(5041));
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-0.2, 0.2);
  protocol::State st;
  st.density = 1.0;
  st.h << side, 0.0, 0.0, side;
  for (int r = 0; r < side; ++r)
    for (int c = 0; c < side; ++c) {
      st.s.push_back(Vec2((c + 0.5 + u(rng)) / side, (r + 0.5 + u(rng)) / side));
      st.radius.push_back(0.52);
      st.v.push_back(Vec2::Zero());
      st.omega.push_back(0.0);
    }
  std::vector<std::uint32_t> shuffle(st.size());
  for (std::size_t k = 0; k < shuffle.size(); ++k) shuffle[k] = std::uint32_t(k);
  std::shuffle(shuffle.begin(), shuffle.end(), rng);
  const protocol::State mixed = protocol::renumbered(st, shuffle);
  const auto sorted = protocol::renumbered(mixed, protocol::spatial_order(mixed));
  const auto again = protocol::spatial_order(sorted);
  for (std::size_t k = 0; k < again.size(); ++k) BOOST_TEST_REQUIRE(again[k] == k);
  // A pair within a diameter and a skin (1.14) crosses at most two boundaries of rows 0.624
  // high, so it is at most four rows apart in memory (the fold puts neighbouring rows two
  // apart) and a row more across the periodic boundary in x: under six rows' discs (119 a
  // row). (Rows one diameter high hold 198 here and pairs span about three of them: in this
  // lattice of equal discs the shorter rows leave the widest entry as it was, 640 against
  // 626, where in the A-0 packing they shortened it by a quarter.)
  const double row = protocol::row_height(sorted.size()) * 2.0 * 0.52;
  const double per_row = double(sorted.size()) / std::floor(side / row);
  PairList list;
  search::VerletList(0.1).build(sorted.s, sorted.radius, sorted.h, list);
  BOOST_TEST_REQUIRE(list.size() > sorted.size());
  std::uint32_t widest = 0;
  for (std::size_t k = 0; k < list.size(); ++k) widest = std::max(widest, list.j[k] - list.i[k]);
  BOOST_TEST_MESSAGE("widest entry " << widest << ", " << per_row << " discs a row");
  BOOST_TEST(double(widest) < 6.0 * per_row);
}

BOOST_AUTO_TEST_CASE(a_small_protocol_runs_end_to_end) {
  const auto out = std::filesystem::temp_directory_path() / "gdem-protocol-test";
  std::filesystem::remove_all(out);
  std::filesystem::create_directories(out);
  auto doc = json::parse(R"({"particles": {"count": 100, "seed": 2}, "stages": [
      {"type": "lattice"}, {"type": "shake", "diameters": 3},
      {"type": "compress", "mu": 0.3, "equilibrium": {"stress_tolerance": 1e-3, "kinetic_energy": 1e-6}},
      {"type": "dilate"}, {"type": "save", "file": "dilated.json"},
      {"type": "shear", "mu": 0.3, "gamma_max": 0.004, "inertial_number": 1e-2}]})");
  const auto p = protocol::parse_protocol(doc, ".");
  bool converged = false;
  const auto summary = protocol::run_protocol(p, protocol::initial_state(p), out, converged);
  BOOST_TEST(converged);
  BOOST_REQUIRE(summary["stages"].size() == 6u);
  for (const auto& s : summary["stages"])
    for (const char* key :
         {"name", "steps", "time", "wall_seconds", "particle_steps_per_second", "void_ratio",
          "contacts", "rattler_fraction", "coordination", "coordination_all", "pressure"})
      if (s["type"] != "save") BOOST_TEST(s.contains(key), s["name"] << " lacks " << key);
  const auto& compress = summary["stages"][2];
  BOOST_TEST(std::abs(compress["pressure"].get<double>() - 1.0) < 1e-3);
  BOOST_TEST(summary["stages"][3]["contacts"].get<int>() == 0);  // dilation opened them all
  const auto& shear = summary["stages"][5];
  for (const char* key :
       {"tau_over_sigma_n_max", "gamma_at_peak", "friction_angle_deg", "eps_v_final"})
    BOOST_TEST(shear.contains(key));
  BOOST_TEST(shear["gamma"].get<double>() >= 0.004);
  BOOST_TEST(std::filesystem::exists(out / "state.json"));
  BOOST_TEST(std::filesystem::exists(out / "dilated.json"));
  BOOST_TEST(std::filesystem::exists(out / "5-shear.csv"));
  const auto final_state = protocol::read_state(out / "state.json");
  BOOST_TEST(final_state.size() == 100u);
  BOOST_TEST(!final_state.springs.empty());
  // Everything the run wrote is what a fresh run there would remove, and nothing else is.
  const auto own = protocol::earlier_run_files(out);
  for (const auto& e : std::filesystem::directory_iterator(out))
    BOOST_TEST(own.count(e.path()) == 1u, e.path() << " is not recognised as the run's");
}

BOOST_AUTO_TEST_CASE(a_fresh_run_removes_what_an_earlier_run_left_by_its_records_alone) {
  namespace fs = std::filesystem;
  const auto out = fs::temp_directory_path() / "gdem-earlier-run";
  fs::remove_all(out);
  fs::create_directories(out / "snapshots");
  const auto put = [&](const fs::path& name, const std::string& text = "x") {
    std::ofstream(out / name) << text;
  };
  // The records: a summary of two stages and a save, a checkpoint one stage further on (the
  // name "../above" is one no run can write: not a file of the directory).
  put("summary.json", R"({"stages": [{"name": "S0"}, {"name": "S1"}, {"name": "keep",
      "file": "kept.json"}]})");
  put("checkpoint.json", R"({"summary": {"stages": [{"name": "S0"}, {"name": "S1"},
      {"name": "keep", "file": "kept.json"}, {"name": "S2"}, {"name": "x", "file": "../above"}]}})");
  const std::vector<std::string> theirs = {"0-S0.csv",
                                           "1-S1.csv",
                                           "kept.json",
                                           "3-S2.csv",
                                           "state.json",
                                           "last_good_state.json",
                                           "discs.pvd",
                                           "snapshots/1-S1-0000000100-discs.vtp",
                                           "snapshots/3-S2-0000004000-contacts.vtp",
                                           "state.json.tmp.4242",
                                           "snapshots/1-S1-0000000200-discs.vtp.tmp.7"};
  const std::vector<std::string> users = {"notes.txt",
                                          "9-mine.csv",
                                          "2-keep.csv",
                                          "snapshots/mine.vtp",
                                          "snapshots/1--0000000100-discs.vtp",
                                          "snapshots/x-S1-0000000100-discs.vtp",
                                          "snapshots/1-S1-000000100-discs.vtp",
                                          "snapshots/1-S1-0000000100-disc.vtp",
                                          "S1.csv",
                                          "state.json.tmp"};
  BOOST_TEST(protocol::detail::snapshot_name("12-a-b-0000000001-contacts.vtp"));  // (a dashed name)
  for (const auto& f : theirs) put(f);
  for (const auto& f : users) put(f);
  put("../above", "outside");
  const auto removed = protocol::remove_temporaries(out);
  BOOST_TEST(removed == 2u);
  BOOST_TEST(!fs::exists(out / "state.json.tmp.4242"));
  BOOST_TEST(fs::exists(out / "state.json"));
  // (a new run that starts from the old one's state.json keeps it)
  const auto cleared = protocol::clear_earlier_run(out, out / "state.json");
  BOOST_TEST(cleared.size() == theirs.size() - 3 + 2);  // (+ summary.json, checkpoint.json)
  BOOST_TEST(fs::exists(out / "state.json"));
  fs::remove(out / "state.json");
  for (const auto& f : theirs) BOOST_TEST(!fs::exists(out / f), f);
  for (const auto& f : users) BOOST_TEST(fs::exists(out / f), f);
  BOOST_TEST(!fs::exists(out / "summary.json"));
  BOOST_TEST(fs::exists(out / "../above"));
  // Unreadable records name nothing but the fixed names.
  put("summary.json", "{not json");
  put("0-S0.csv");
  BOOST_TEST(protocol::clear_earlier_run(out) == std::vector<std::string>{"summary.json"});
  BOOST_TEST(fs::exists(out / "0-S0.csv"));
  fs::remove(out / "../above");
  fs::remove_all(out);
}

namespace {
std::string file_text(const std::filesystem::path& path) {
  std::ifstream f(path);
  return {std::istreambuf_iterator<char>(f), {}};
}
}  // namespace

BOOST_AUTO_TEST_CASE(a_shear_stopped_within_a_row_resumes_bit_for_bit) {
  // A shear whose rows are longer than a chunk of steps: a stop asked for before the run is
  // taken at the first safe point, one chunk into the first row. The checkpoint must say how
  // much of that row is left, and the resumed run must write what an uninterrupted one does.
  const auto dir = std::filesystem::temp_directory_path() / "gdem-midrow";
  std::filesystem::remove_all(dir);
  for (const char* d : {"prep", "whole", "stopped"}) std::filesystem::create_directories(dir / d);
  auto prep = json::parse(R"({"particles": {"count": 100, "seed": 3}, "stages": [
      {"type": "lattice"}, {"type": "shake", "diameters": 1},
      {"type": "compress", "mu": 0.3, "equilibrium": {"stress_tolerance": 1e-3, "kinetic_energy": 1e-6}}]})");
  bool converged = true;
  const auto pp = protocol::parse_protocol(prep, ".");
  protocol::run_protocol(pp, protocol::initial_state(pp), dir / "prep", converged);
  const auto doc = json::parse(R"({"particles": {"from": ")" + (dir / "prep/state.json").string() +
                               R"("}, "checkpoint_every_seconds": 1e9, "stages": [{"type": "shear",
      "mu": 0.3, "gamma_max": 0.003, "record_every": 0.0015, "inertial_number": 1e-2}]})");
  const json source = {{"protocol", doc}, {"base_dir", "."}};
  const auto p = protocol::parse_protocol(doc, ".");
  protocol::run_protocol(p, protocol::initial_state(p), dir / "whole", converged, source);

  protocol::detail::pending_signal() = SIGTERM;
  int stopped_by = 0;
  try {
    protocol::run_protocol(p, protocol::initial_state(p), dir / "stopped", converged, source);
  } catch (const protocol::Interrupted& e) {
    stopped_by = e.signal();
  }
  protocol::detail::pending_signal() = 0;
  BOOST_REQUIRE(stopped_by == SIGTERM);
  const auto ck = protocol::read_checkpoint(dir / "stopped");
  const auto& loop = ck.at("stage_state").at("loop");
  const auto steps = ck.at("stage_state").at("simulation").at("steps").get<std::size_t>();
  BOOST_TEST(steps == 500u);                                // one chunk in
  BOOST_TEST(loop.at("row_left").get<std::size_t>() > 0u);  // and within the first row
  BOOST_TEST(!std::filesystem::exists(dir / "stopped/0-shear.csv"));
  // A doctored checkpoint is refused, naming what is wrong: a row longer than a row (the
  // stage would run on for it), rows that are not the time series' numbers (they would be
  // copied into the CSV).
  const auto refused = [&](const char* pointer, const json& value) {
    json bad = ck;
    bad[json::json_pointer(pointer)] = value;
    try {
      protocol::run_protocol(p, {}, dir / "stopped", converged, source, &bad);
    } catch (const io::InputError& e) {
      return std::string(e.what());
    }
    return std::string("(accepted)");
  };
  const std::string long_row = refused("/stage_state/loop/row_left", 1e15);
  BOOST_TEST(
      long_row.find("$.stage_state.loop.row_left: must be at most a row's") != std::string::npos,
      long_row);
  const std::string text = refused("/stage_state/series/csv", "0,1,2\n");
  BOOST_TEST(text.find("$.stage_state.series: not a time series: row 1 of \"csv\" has 3 values") !=
                 std::string::npos,
             text);
  std::string row = ck.at("stage_state").at("series").at("csv").get<std::string>();
  BOOST_REQUIRE(row.find(',') != std::string::npos);
  row.replace(row.find(','), 1, ",=cmd|x,");  // (a field that is not a number)
  const std::string injected = refused("/stage_state/series/csv", row);
  BOOST_TEST(injected.find("has '=cmd|x' where a number belongs") != std::string::npos, injected);
  protocol::run_protocol(p, {}, dir / "stopped", converged, source, &ck);
  BOOST_TEST(!std::filesystem::exists(dir / "stopped/checkpoint.json"));
  // rows at strains 0, 0.0015 and 0.003, each once (the last is also the final state)
  std::istringstream csv(file_text(dir / "whole/0-shear.csv"));
  std::string line;
  std::vector<long> steps_of_rows;
  std::getline(csv, line);
  while (std::getline(csv, line)) steps_of_rows.push_back(std::stol(line));
  BOOST_TEST(steps_of_rows.size() == 3u);
  for (std::size_t k = 1; k < steps_of_rows.size(); ++k)
    BOOST_TEST(steps_of_rows[k] > steps_of_rows[k - 1]);
  for (const char* f : {"0-shear.csv", "state.json"}) {
    const auto whole = file_text(dir / "whole" / f);
    BOOST_TEST(whole.size() > 100u, f);
    BOOST_TEST((whole == file_text(dir / "stopped" / f)), f);
  }
}

BOOST_AUTO_TEST_CASE(a_compression_stopped_between_checks_resumes_bit_for_bit) {
  // Checks 2000 steps apart: a signal is answered at the first safe point, 500 steps in (a
  // pending signal stops the run after its lattice, the resumed one there), and the run
  // resumed from that checkpoint writes what an uninterrupted one does.
  const auto dir = std::filesystem::temp_directory_path() / "gdem-between-checks";
  std::filesystem::remove_all(dir);
  const auto doc = json::parse(R"({"particles": {"count": 64, "seed": 6},
      "checkpoint_every_seconds": 1e9, "record_every_steps": 1000, "stages": [{"type": "lattice"},
      {"type": "compress", "mu": 0.3, "equilibrium": {"check_every": 2000, "max_steps": 6000}}]})");
  const json source = {{"protocol", doc}, {"base_dir", "."}};
  const auto p = protocol::parse_protocol(doc, ".");
  bool converged = true;
  for (const char* d : {"whole", "stopped"}) std::filesystem::create_directories(dir / d);
  protocol::run_protocol(p, protocol::initial_state(p), dir / "whole", converged, source);
  json ck;
  for (int stop = 0; stop < 2; ++stop) {
    protocol::detail::pending_signal() = SIGTERM;
    try {
      protocol::run_protocol(p, stop ? protocol::State{} : protocol::initial_state(p),
                             dir / "stopped", converged, source, stop ? &ck : nullptr);
      BOOST_ERROR("the run did not stop");
    } catch (const protocol::Interrupted&) {
    }
    protocol::detail::pending_signal() = 0;
    ck = protocol::read_checkpoint(dir / "stopped");
  }
  BOOST_TEST(ck.at("stage").get<int>() == 1);
  BOOST_TEST(ck.at("stage_state").at("loop").at("steps").get<std::size_t>() == 500u);
  BOOST_TEST(ck.at("stage_state").at("simulation").at("steps").get<std::size_t>() == 500u);
  protocol::run_protocol(p, {}, dir / "stopped", converged, source, &ck);
  for (const char* f : {"1-compress.csv", "state.json"}) {
    const auto whole = file_text(dir / "whole" / f);
    BOOST_TEST(whole.size() > 100u, f);
    BOOST_TEST((whole == file_text(dir / "stopped" / f)), f);
  }
  std::filesystem::remove_all(dir);
}

BOOST_AUTO_TEST_CASE(a_doctored_checkpoint_inside_a_shake_or_a_compression_is_refused) {
  // Stopped by a signal inside the stage (a pending signal stops a run after its lattice, and
  // the resumed run at the stage's first safe point), the checkpoint's loop state doctored:
  // a negative distance travelled, a compression's count of passed checks at the rule's hold.
  const auto dir = std::filesystem::temp_directory_path() / "gdem-doctored";
  std::filesystem::remove_all(dir);
  const auto inside = [&](const std::string& stage, const char* name) {
    const auto doc = json::parse(R"({"particles": {"count": 64, "seed": 5},
        "checkpoint_every_seconds": 1e9, "stages": [{"type": "lattice"}, )" +
                                 stage + "]}");
    const json source = {{"protocol", doc}, {"base_dir", "."}};
    const auto p = protocol::parse_protocol(doc, ".");
    const auto out = dir / name;
    std::filesystem::create_directories(out);
    bool converged = true;
    json ck;
    for (int stop = 0; stop < 2; ++stop) {
      protocol::detail::pending_signal() = SIGTERM;
      try {
        protocol::run_protocol(p, stop ? protocol::State{} : protocol::initial_state(p), out,
                               converged, source, stop ? &ck : nullptr);
        BOOST_ERROR("the run did not stop");
      } catch (const protocol::Interrupted&) {
      }
      protocol::detail::pending_signal() = 0;
      ck = protocol::read_checkpoint(out);
    }
    BOOST_TEST(ck.at("stage").get<int>() == 1);
    return std::tuple{p, source, out, ck};
  };
  const auto refused = [](const auto& run, const char* pointer, const json& value) {
    auto [p, source, out, ck] = run;
    ck[json::json_pointer(pointer)] = value;
    bool converged = true;
    try {
      protocol::run_protocol(p, {}, out, converged, source, &ck);
    } catch (const io::InputError& e) {
      return std::string(e.what());
    }
    return std::string("(accepted)");
  };
  const auto shake = inside(R"({"type": "shake", "diameters": 1})", "shake");
  BOOST_TEST(std::get<3>(shake).at("stage_state").at("loop").at("path").size() == 64u);
  const std::string path = refused(shake, "/stage_state/loop/path/3", -1.0);
  BOOST_TEST(path.find("$.stage_state.loop.path: must hold one finite distance >= 0 per disc") !=
                 std::string::npos,
             path);
  const auto compress = inside(R"({"type": "compress", "equilibrium": {"hold": 3}})", "compress");
  const std::string passed = refused(compress, "/stage_state/loop/passed", 3);
  BOOST_TEST(passed.find("$.stage_state.loop: last_row must be at most steps, and passed below "
                         "the rule's hold (3)") != std::string::npos,
             passed);
  std::filesystem::remove_all(dir);
}

namespace {
// Runs a protocol that must blow up; returns the message, after checking that the run
// stopped and left a last good state of its 100 discs.
std::string blow_up_message(const std::string& protocol_text, const char* dir) {
  const auto out = std::filesystem::temp_directory_path() / dir;
  std::filesystem::remove_all(out);
  std::filesystem::create_directories(out);
  const auto p = protocol::parse_protocol(json::parse(protocol_text), ".");
  bool converged = true;
  std::string what;
  try {
    protocol::run_protocol(p, protocol::initial_state(p), out, converged);
    BOOST_ERROR("the run did not stop");
  } catch (const BlowUp& e) {
    what = e.what();
    BOOST_TEST_MESSAGE(what);
  }
  BOOST_TEST(protocol::read_state(out / "last_good_state.json").size() == 100u);
  return what;
}
}  // namespace

BOOST_AUTO_TEST_CASE(a_threaded_protocol_repeats_bit_for_bit) {
  // "threads": 2 (an OpenMP build): two runs of the same protocol write the same final state.
  // Short stages (the compression stops at its step budget): every stage type's loop runs
  // threaded, and the test stays quick under sanitizers.
  auto doc = json::parse(R"({"particles": {"count": 100, "seed": 4}, "threads": 2, "stages": [
      {"type": "lattice"}, {"type": "shake", "diameters": 0.2},
      {"type": "compress", "mu": 0.3, "equilibrium": {"max_steps": 20000}},
      {"type": "shear", "mu": 0.3, "gamma_max": 0.001, "inertial_number": 1e-2}]})");
  if (!parallel::available) {
    BOOST_TEST(error_of(doc).first == "$.threads");
    return;
  }
  std::string states[2];
  for (int run = 0; run < 2; ++run) {
    const auto out =
        std::filesystem::temp_directory_path() / ("gdem-threads-" + std::to_string(run));
    std::filesystem::remove_all(out);
    std::filesystem::create_directories(out);
    const auto p = protocol::parse_protocol(doc, ".");
    bool converged = false;
    protocol::run_protocol(p, protocol::initial_state(p), out, converged);
    std::ifstream f(out / "state.json");
    states[run].assign(std::istreambuf_iterator<char>(f), {});
  }
  BOOST_TEST(states[0].size() > 1000u);
  BOOST_TEST((states[0] == states[1]));
}

BOOST_AUTO_TEST_CASE(a_kinetic_energy_runaway_stops_the_run_naming_step_and_disc) {
  // A sparse lattice of 100 discs moving at speed 1 (0.39 sigma0 d^2 per disc): a compression
  // from it with a limit of 0.05 must stop at the first check and say where. (A shaking
  // stage's own energy at or above the limit is refused when the protocol is read.)
  protocol::State st;
  st.h = 10.0 * Mat2::Identity();
  for (int k = 0; k < 100; ++k) {
    st.radius.push_back(0.2);
    st.s.emplace_back(0.05 + 0.1 * (k % 10), 0.05 + 0.1 * (k / 10));
    st.v.emplace_back(k % 2 ? 1.0 : -1.0, 0.0);
    st.omega.push_back(0.0);
  }
  const auto state = std::filesystem::temp_directory_path() / "gdem-runaway-state.json";
  protocol::write_state(state, st);
  const auto what = blow_up_message(R"({"particles": {"from": ")" + state.string() +
                                        R"("}, "max_kinetic_energy": 0.05,
      "stages": [{"type": "compress", "name": "squeeze"}]})",
                                    "gdem-runaway-test");
  for (const char* part :
       {"stage 'squeeze'", "kinetic-energy runaway at step", "max_kinetic_energy = 0.05",
        "fastest disc", "lower dt_factor", "last_good_state.json"})
    BOOST_TEST(what.find(part) != std::string::npos, part);
}

BOOST_AUTO_TEST_CASE(a_blow_up_stops_the_run_saying_what_and_keeps_the_last_good_state) {
  // Gear at dt = 1.0 sqrt(m_min/kN) is past its stability limit: once the compression has
  // built lasting contacts, it explodes (which check sees it first, the overlap, a non-finite
  // value or the energy, depends on the trajectory's rounding).
  const auto what = blow_up_message(R"({"particles": {"count": 100}, "dt_factor": 1.0,
      "allow_unstable_dt": true, "stages": [{"type": "lattice"}, {"type": "compress"}]})",
                                    "gdem-blowup-test");
  BOOST_TEST(what.find("stage 'compress'") != std::string::npos);
  BOOST_TEST(what.find("dt_factor = 1") != std::string::npos);
  BOOST_TEST((what.find("overlap by") != std::string::npos ||
              what.find("non-finite") != std::string::npos ||
              what.find("kinetic-energy runaway") != std::string::npos));
}
