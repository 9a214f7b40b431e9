// Checkpoints: a simulation's dynamic state saved with SaveArchive and loaded with
// LoadArchive into a simulation built from the same start continues the run bit for bit;
// damaged state is refused with the JSON path of the fault. (The whole-run test, SIGKILL at
// random points and --resume, is tests/cli/kill_resume.py.)
#define BOOST_TEST_MODULE checkpoint
#include <boost/test/unit_test.hpp>

#include <cstdint>
#include <vector>

#include "gdem/catalogue.hpp"
#include "gdem/cell/controlled.hpp"
#include "gdem/io/archive.hpp"
#include "support.hpp"

using namespace gdem;

namespace {

// A dense, moving frictional sample in simple shear at constant sigma_yy (every kind of
// state: spins, springs, cell rates, remaps, Verlet-list references).
template <class Step>
auto sheared_sample(std::size_t n = 100) {
  auto p = test::random_discs<true>(n, 0.4, 0.6, 11, 0.05);
  const double side = test::side_for_void_ratio(p, 0.2);
  contact::LinearFrictional law({{1e4, 0.5}, {1.0, 0.5, 0.0}});
  cell::Controlled cell(test::square(side), cell::Control::simple_shear(0.05, 200.0, 5.0));
  const double dt = 0.02 * std::sqrt(pi * 0.16 / 1e4);
  return Simulation<contact::LinearFrictional, Step, cell::Controlled, search::VerletList>(
      law, cell, search::VerletList(0.05), p, dt);
}

template <class Sim>
void require_identical(const Sim& a, const Sim& b) {
  BOOST_REQUIRE_EQUAL(a.steps(), b.steps());
  for (std::size_t i = 0; i < a.particles().size(); ++i) {
    BOOST_REQUIRE(a.particles().s[i] == b.particles().s[i]);
    BOOST_REQUIRE(a.particles().v[i] == b.particles().v[i]);
    BOOST_REQUIRE(a.particles().angular.omega[i] == b.particles().angular.omega[i]);
  }
  BOOST_REQUIRE(a.cell().h() == b.cell().h());
  BOOST_REQUIRE(a.stress() == b.stress());
  BOOST_REQUIRE_EQUAL(a.pairs().size(), b.pairs().size());
  for (std::size_t k = 0; k < a.pairs().size(); ++k)
    BOOST_REQUIRE_EQUAL(a.history()[k].u, b.history()[k].u);
}

}  // namespace

BOOST_AUTO_TEST_CASE_TEMPLATE(saved_state_continues_bit_for_bit, Step, test::Steppers) {
  auto run = sheared_sample<Step>();
  run.run(3000);
  io::SaveArchive save;
  run.visit_state(save);
  // Round trip through text, as a checkpoint file does.
  const auto text = save.json().dump();
  auto resumed = sheared_sample<Step>();
  const auto doc = nlohmann::json::parse(text);
  io::LoadArchive load(doc, "$");
  resumed.visit_state(load);
  require_identical(run, resumed);
  run.run(3000);
  resumed.run(3000);
  require_identical(run, resumed);
  // The test is not vacuous: the run sheared, touched and slid.
  BOOST_TEST(run.cell().accumulated_strain()(0, 1) > 0.0);
  std::size_t springs = 0;
  for (const auto& h : run.history()) springs += h.u != 0.0;
  BOOST_TEST(springs > 20u);
  BOOST_TEST_MESSAGE(Step::order << ": " << run.pairs().size() << " pairs, " << springs
                                 << " springs, state of " << text.size() << " bytes");
}

BOOST_AUTO_TEST_CASE(damaged_state_is_refused_with_its_path) {
  auto sim = sheared_sample<integrate::Gear3>();
  sim.run(200);
  io::SaveArchive save;
  sim.visit_state(save);
  auto expect_error = [&](nlohmann::json doc, const std::string& where) {
    auto target = sheared_sample<integrate::Gear3>();
    io::LoadArchive load(doc, "$");
    try {
      target.visit_state(load);
      BOOST_ERROR("damaged state accepted: " << where);
    } catch (const io::InputError& e) {
      BOOST_TEST(e.path() == where, e.what());
    }
  };
  auto truncated = save.json();
  truncated["v"].erase(truncated["v"].size() - 1);
  expect_error(truncated, "$.v");
  auto missing = save.json();
  missing["stepper"].erase("b");
  expect_error(missing, "$.stepper.b");
  auto swapped = save.json();
  std::swap(swapped["pair_i"][0], swapped["pair_j"][0]);
  expect_error(swapped, "$.pair_i");
  auto far = save.json();  // an image two cells away: not what any search makes
  far["pair_shift"][0] = 2.0;
  expect_error(far, "$.pair_shift");
  auto text = save.json();
  text["cell"]["h"][0] = "wide";
  expect_error(text, "$.cell.h[0]");
  auto history = save.json();
  history["history"].push_back(0.0);
  expect_error(history, "$.history");
}

BOOST_AUTO_TEST_CASE(simulations_run_side_by_side_in_the_callers_threads_run_as_alone) {
  // A caller's own OpenMP loop over independent simulations (a parameter sweep): each
  // simulation's loops belong to its own team (of one thread here), not to the caller's, so
  // each run is the run it would be alone. (Were a stepper's loop shared out over the
  // caller's team, each thread would move half of its own discs.)
  using Step = integrate::VelocityVerlet;
  using Sim = decltype(sheared_sample<Step>());
  std::vector<Sim> side, alone;
  for (int k = 0; k < 2; ++k) {
    side.push_back(sheared_sample<Step>());
    alone.push_back(sheared_sample<Step>());
  }
  GDEM_PRAGMA(omp parallel for num_threads(2) schedule(static))
  for (int k = 0; k < 2; ++k) {
    for (int n = 0; n < 100; ++n) side[std::size_t(k)].step();
    side[std::size_t(k)].run(400);
  }
  for (int k = 0; k < 2; ++k) {
    alone[std::size_t(k)].run(500);
    require_identical(side[std::size_t(k)], alone[std::size_t(k)]);
  }
}

BOOST_AUTO_TEST_CASE(the_team_barrier_holds_every_thread_until_all_have_written) {
  // parallel::Barrier, the team's barrier in a step: in each round every thread writes its
  // slot (a plain store), crosses, reads every slot, and crosses again before the next write.
  // A thread let through early, or a store not yet seen after the crossing, reads a slot
  // still holding the round before. Teams of 2 and 3 threads (3: more than this machine's
  // CPUs, so waiting threads must give theirs up).
#ifdef _OPENMP
  for (const int team : {2, 3}) {
    parallel::Barrier barrier;
    constexpr int rounds = 3000, stride = 16;  // (a slot per cache line)
    std::vector<int> slot(std::size_t(team * stride), -1);
    int stale = 0, met = 0;
    GDEM_PRAGMA(omp parallel num_threads(team) reduction(+ : stale, met)) {
      const auto t = std::size_t(parallel::team_rank());
      met = parallel::team_size();
      for (int r = 0; r < rounds; ++r) {
        slot[t * stride] = r;
        barrier.wait();
        for (int u = 0; u < team; ++u) stale += slot[std::size_t(u * stride)] != r;
        barrier.wait();
      }
    }
    BOOST_TEST(met == team * team);  // (every thread saw a team of `team`)
    BOOST_TEST(stale == 0);
  }
  parallel::Barrier alone;
  alone.wait();  // (outside a team: at once)
  // The completion step runs once per crossing, on the last thread in, before any leaves.
  for (const int team : {2, 3}) {
    parallel::Barrier barrier;
    constexpr int rounds = 1000;
    int completions = 0, behind = 0;
    GDEM_PRAGMA(omp parallel num_threads(team) reduction(+ : behind)) {
      for (int r = 0; r < rounds; ++r) {
        barrier.wait([&] { ++completions; });
        behind += completions != r + 1;  // (read after the crossing, before the next one)
        barrier.wait();
      }
    }
    BOOST_TEST(completions == rounds);
    BOOST_TEST(behind == 0);
  }
#else
  // (built without OpenMP: one thread; the barrier passes at once, its last step run once)
  BOOST_TEST(parallel::team_size() == 1);
  parallel::Barrier alone;
  int completions = 0;
  alone.wait([&] { ++completions; });
  BOOST_TEST(completions == 1);
  BOOST_TEST_MESSAGE("built without OpenMP: no teams");
#endif
}

BOOST_AUTO_TEST_CASE(a_team_split_follows_the_threads_speeds_and_ignores_stalls) {
  // parallel::Balance on made-up times: thread 1 takes twice thread 0's time per share
  // (a CPU at half speed). Balanced shares are 2/3 and 1/3, reached within the moves' limit
  // (0.02 per window of 32 steps); a stall of one step in a window (1000 times the step) does
  // not move them.
  parallel::Balance split;
  split.reset(2);
  const auto window = [&](double slow, std::uint64_t stall) {
    for (std::size_t k = 0; k < parallel::Balance::window; ++k) {
      const auto& x = split.shares();
      split.note(0, std::uint64_t(1e6 * x[0]));
      split.note(1, std::uint64_t(1e6 * slow * x[1]) * (k == 7 ? stall : 1));
    }
    split.update();
  };
  for (int w = 0; w < 30; ++w) window(2.0, 1);
  BOOST_TEST(split.shares()[0] == 2.0 / 3.0, boost::test_tools::tolerance(0.01));
  BOOST_TEST(split.shares()[0] + split.shares()[1] == 1.0, boost::test_tools::tolerance(1e-12));
  const double settled = split.shares()[0];
  window(2.0, 1000);
  BOOST_TEST(split.shares()[0] == settled, boost::test_tools::tolerance(0.005));
  // The blocks: aligned starts, in order, covering [0, n); an equal split for another team.
  const std::size_t n = 5041;
  BOOST_TEST(split.start(0, 2, n, 8) == 0u);
  BOOST_TEST(split.start(1, 2, n, 8) % 8 == 0u);
  BOOST_TEST(double(split.start(1, 2, n, 8)) == settled * n, boost::test_tools::tolerance(0.01));
  BOOST_TEST(split.start(2, 2, n, 8) == n);
  BOOST_TEST(split.start(1, 3, n, 8) == n / 3 / 8 * 8);
  // Fixed shares stay.
  split.set_shares({3.0, 1.0}, false);
  window(5.0, 1);
  BOOST_TEST(split.shares()[0] == 0.75);
}

BOOST_AUTO_TEST_CASE(threaded_runs_are_the_one_thread_run_bit_for_bit) {
  // Threads (OpenMP builds): any thread count gives the one-thread trajectory, bit for bit,
  // whatever the timing. Each disc's force is gathered from its list entries in list order,
  // every entry is evaluated in the same lane group whatever the team, and the virial that
  // the cell's stress control sees is the sum of fixed chunks' sums in list order. (A sheared
  // sample large enough for several chunks per thread of the largest team.)
  using Step = integrate::VelocityVerlet;
  auto serial = sheared_sample<Step>(800);
  BOOST_CHECK_THROW(serial.set_threads(0), std::invalid_argument);
#ifdef _OPENMP
  auto a = sheared_sample<Step>(800), b = sheared_sample<Step>(800), c = sheared_sample<Step>(800);
  a.set_threads(2);
  b.set_threads(2);
  c.set_threads(3);
  serial.run(1);
  a.run(1);
  b.run(1);
  c.run(1);
  for (std::size_t i = 0; i < a.particles().size(); ++i) {
    BOOST_TEST_REQUIRE((a.particles().f[i] == c.particles().f[i]));
    BOOST_TEST_REQUIRE((a.particles().f[i] == serial.particles().f[i]));
    BOOST_TEST_REQUIRE(a.particles().angular.torque[i] == c.particles().angular.torque[i]);
    BOOST_TEST_REQUIRE(a.particles().angular.torque[i] == serial.particles().angular.torque[i]);
  }
  for (int round = 0; round < 3; ++round) {
    for (auto* sim : {&a, &b, &c, &serial}) sim->run(1000);
    require_identical(a, b);
    require_identical(a, c);
    require_identical(a, serial);
  }
  // Any split of the discs and of the list gives the same trajectory: fixed uneven shares.
  auto d = sheared_sample<Step>(800);
  d.set_threads(2);
  d.disc_split().set_shares({0.8, 0.2}, false);
  d.entry_split().set_shares({0.3, 0.7}, false);
  d.run(1000);
  auto e = sheared_sample<Step>(800);
  e.run(1000);
  require_identical(d, e);
  BOOST_TEST(d.disc_split().shares()[0] == 0.8);
  BOOST_TEST(a.pairs().size() > 3u * 3u * 128u);  // at least 3 chunks per thread of 3
  BOOST_TEST(a.cell().accumulated_strain()(0, 1) > 0.0);
#else
  BOOST_CHECK_THROW(serial.set_threads(2), std::invalid_argument);
  BOOST_TEST_MESSAGE("built without OpenMP: one thread only");
#endif
}
