// The vectorised contact kernel against the same law evaluated one contact at a time.
//
// CTest builds this file twice: for the baseline instruction set (kernel_test, two lanes) and
// for the build machine (kernel_test_native, -march=native: eight lanes and the packed-record
// transposes on an AVX-512 machine), so that each path the kernel compiles to is checked.
#define BOOST_TEST_MODULE kernel
#include <boost/test/unit_test.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include "gdem/catalogue.hpp"
#include "gdem/protocol/state.hpp"
#include "support.hpp"

using namespace gdem;
using namespace gdem::test;

namespace {

/// The study's frictional law hidden behind a non-template evaluate: the driver must take it
/// one contact at a time (the path any user law written for doubles alone takes).
struct ScalarFrictional {
  using History = contact::LinearFrictional::History;
  static constexpr bool produces_torque = true;
  contact::LinearFrictional law;
  ContactForce evaluate(const ContactKinematics& k, History& h) const { return law.evaluate(k, h); }
  double friction_coefficient() const { return law.friction_coefficient(); }
  double normal_stiffness() const { return law.normal_stiffness(); }
};

static_assert(VectorisedLaw<contact::LinearFrictional>);
static_assert(VectorisedLaw<contact::LinearFrictionless>);
static_assert(ContactLaw<ScalarFrictional> && !VectorisedLaw<ScalarFrictional>);

contact::LinearFrictional frictional(double zeta_t = 0.0) {
  contact::LinearFrictional::Params p;
  p.normal = {1e4, 0.7};
  p.tangential = {1.0, 0.5, zeta_t};
  return contact::LinearFrictional(p);
}

// A dense, sheared, moving snapshot: 400 discs of radius 0.4-0.6 at packing fraction ~0.9 in a
// cell sheared by 0.2 and deformed at a constant rate, so that every term of the kernel (the
// affine velocity, the image shifts, rotation, sliding and sticking springs, separating
// pairs) is exercised, and the list length is not a multiple of any vector width.
template <class Step = integrate::VelocityVerlet, class Law>
auto sheared_sim(Law law) {
  const double l = std::sqrt(400 * pi * 0.25 * 1.04 / 0.9);
  auto p = random_discs<true>(400, 0.4, 0.6, 7, 0.5);
  cell::Control shear;
  shear.velocity_gradient(0, 1) = 0.05;
  shear.mass = 1.0;
  cell::Controlled cell(sheared(l, 0.2), shear);
  // (one level: the skin's pairs, apart, fill lanes that the selects must discard)
  Simulation<Law, Step, cell::Controlled, search::VerletList> sim(
      std::move(law), cell, search::VerletList(0.1, 0.1), std::move(p), 2e-4);
  return sim;
}

// The kernel's two forms for a stepper: its increments dt v and dt w (kick-drift) or stored
// (Gear: with AVX-512 its record holds dtheta, and the spins are gathered only for a law with
// a tangential dashpot, zeta_t > 0, which reads the slip rate).
template <class Step>
void vector_lanes_match_scalar(double zeta_t) {
  auto fast = sheared_sim<Step>(frictional(zeta_t));
  auto slow = sheared_sim<Step>(ScalarFrictional{frictional(zeta_t)});
  BOOST_TEST_MESSAGE("zeta_t " << zeta_t << ", lanes per vector: " << simd::width
                               << ", packed records: " << (simd::transposes ? "yes" : "no")
                               << ", list entries: " << fast.pairs().size());
  BOOST_TEST(fast.pairs().size() % 8 != 0);
  // With AVX-512 a group of 8 entries whose discs i lie within 8 consecutive ones takes them
  // by permutations of the arrays (simd::Window8), any other by record transposes: the list
  // must have both kinds for the comparison to cover both. (Gear transposes both ends of
  // every group: its increments are in the records alone. The list rebuilt with them there,
  // their records must keep them: else the runs part within the 200 steps.)
  if constexpr (simd::transposes) {
    using Sim = decltype(fast);
    std::size_t windowed = 0, transposed = 0;
    const auto& pi = fast.pairs().i;
    for (std::size_t k = 0; k + simd::width <= pi.size(); k += simd::width)
      ++(Sim::windowed_group(pi.data(), k, fast.particles().size()) ? windowed : transposed);
    BOOST_TEST_MESSAGE("groups of 8 within a window of discs i: " << windowed << ", other "
                                                                  << transposed);
    BOOST_TEST(windowed > 0);
    BOOST_TEST(transposed > 0);
  }
  double worst_force = 0.0, worst_torque = 0.0, worst_history = 0.0, worst_position = 0.0;
  for (int step = 0; step < 200; ++step) {
    fast.step();
    slow.step();
    const auto &a = fast.particles(), &b = slow.particles();
    double scale = 0.0;
    for (std::size_t i = 0; i < a.size(); ++i) scale = std::max(scale, b.f[i].norm());
    for (std::size_t i = 0; i < a.size(); ++i) {
      worst_force = std::max(worst_force, (a.f[i] - b.f[i]).norm() / scale);
      worst_torque =
          std::max(worst_torque, std::abs(a.angular.torque[i] - b.angular.torque[i]) / scale);
      worst_position = std::max(worst_position, (a.s[i] - b.s[i]).norm());
    }
    BOOST_REQUIRE(fast.pairs().size() == slow.pairs().size());
    for (std::size_t k = 0; k < fast.pairs().size(); ++k)
      worst_history = std::max(worst_history, std::abs(fast.history()[k].u - slow.history()[k].u));
  }
  BOOST_TEST_MESSAGE("200 steps: force " << worst_force << ", torque " << worst_torque
                                         << " (of the largest force), spring " << worst_history
                                         << ", position " << worst_position);
  // The lanes differ from the scalar path only by rounding (1 / sqrt by an estimate refined
  // with Newton steps on AVX-512, the virial summed per lane): a few ulps per step, which
  // the 200 steps grow to about 2e-14 of the largest force (springs 4e-15, positions 3e-16).
  // Without AVX-512 a lane computes what the scalar path does, bit for bit.
  const double exact = simd::transposes ? 1.0 : 0.0;
  BOOST_TEST(worst_force <= exact * 1e-12);
  BOOST_TEST(worst_torque <= exact * 1e-12);
  BOOST_TEST(worst_history <= exact * 1e-13);
  BOOST_TEST(worst_position <= exact * 1e-13);
  const Mat2 d = fast.contact_stress() - slow.contact_stress();
  BOOST_TEST(d.norm() < 1e-10 * slow.contact_stress().norm());
  // The cell's virial, summed per lane in the kernel, against the entries' sum at the
  // positions the forces saw: those of now for the kick-drift steppers.
  if constexpr (IncrementsFromVelocity<Step>) {
    Mat2 entries = Mat2::Zero();
    fast.for_each_contact(
        [&](auto, auto, const Vec2& l, const Vec2& f) { entries -= f * l.transpose(); });
    BOOST_TEST((fast.contact_virial() - entries).norm() < 1e-13 * entries.norm());
  }
  BOOST_TEST(fast.deepest_contact().ratio == slow.deepest_contact().ratio,
             boost::test_tools::tolerance(1e-12));
  BOOST_TEST(fast.deepest_contact().i == slow.deepest_contact().i);
  BOOST_TEST(fast.deepest_contact().j == slow.deepest_contact().j);
}

}  // namespace

BOOST_AUTO_TEST_CASE(vector_lanes_match_one_contact_at_a_time) {
  BOOST_TEST(!reads_slip_rate(contact::NoTangential{}));
  BOOST_TEST(!reads_slip_rate(frictional(0.0)));
  BOOST_TEST(reads_slip_rate(frictional(0.3)));
  BOOST_TEST(reads_slip_rate(ScalarFrictional{frictional(0.0)}));  // (no member: assumed)
  vector_lanes_match_scalar<integrate::VelocityVerlet>(0.0);
  vector_lanes_match_scalar<integrate::VelocityVerlet>(0.3);
  vector_lanes_match_scalar<integrate::Gear3>(0.0);
  vector_lanes_match_scalar<integrate::Gear3>(0.3);
}

BOOST_AUTO_TEST_CASE(coincident_discs_are_refused_by_the_vector_path) {
  // Two discs at one point, among others, in whatever lane they fall: the kernel cannot
  // compute a normal and says which pair.
  const Mat2 h = square(10.0);
  std::vector<Disc> list;
  for (int k = 0; k < 20; ++k) list.push_back({Vec2(0.5 + 0.45 * k, 5.0), 0.25});
  list.push_back({list[13].r, 0.25});
  auto p = discs<true>(h, list);
  try {
    Simulation<contact::LinearFrictional, integrate::VelocityVerlet, cell::Fixed,
               search::VerletList>
        sim(frictional(), cell::Fixed(h), search::VerletList(0.1), std::move(p), 1e-4);
    BOOST_FAIL("coincident discs were accepted");
  } catch (const std::runtime_error& e) {
    BOOST_TEST_MESSAGE(e.what());
    BOOST_TEST(std::string(e.what()).find("discs 13 and 20") != std::string::npos);
  }
  // Met in the middle of run(n), by one thread and by a team of threads: the run (the team
  // together) stops, and the caller gets the error with the steps done before it.
  list.back().r = Vec2(5.0, 8.0);  // (apart at first, then moved onto disc 13 mid-run)
  const auto refused_mid_run = [&](int threads, std::size_t waves) {
    Simulation<contact::LinearFrictional, integrate::VelocityVerlet, cell::Fixed,
               search::VerletList>
        sim(frictional(), cell::Fixed(h), search::VerletList(0.1), discs<true>(h, list), 1e-4);
    if (threads > 1) sim.set_threads(threads);
    sim.set_wavefront(waves);
    sim.run(3);
    sim.particles().s[20] = sim.particles().s[13];  // (no restart: the list is rebuilt in run)
    try {
      sim.run(10);
      BOOST_FAIL("coincident discs were accepted in a run of " << threads << " thread(s)");
    } catch (const std::runtime_error& e) {
      BOOST_TEST(std::string(e.what()).find("discs 13 and 20") != std::string::npos);
      BOOST_TEST(sim.steps() == 3u);
    }
  };
  refused_mid_run(1, 0);
  refused_mid_run(1, 4);  // (one thread's waves: the round is undone, then stepped)
  if (parallel::available) refused_mid_run(2, 0);
  if (parallel::available) refused_mid_run(2, 4);  // (a team's waves: undone, then stepped)
}

namespace {

// A triangular lattice of 40 x 50 discs (or columns x rows) of radius 0.45-0.49 at spacing 1
// (gaps within the list's skin) with random velocities of up to 0.5: the discs collide with
// their neighbours and the list is rebuilt now and then, not every few steps. Renumbered in
// spatial order (each disc's neighbours near it in the arrays), or else shuffled.
protocol::State lively_state(int columns = 40, int rows = 50, bool spatial = true) {
  const double row_height = std::sqrt(3.0) / 2.0;
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  protocol::State st;
  st.density = 1.0;
  st.h << columns, 0.0, 0.0, rows * row_height;
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < columns; ++c) {
      st.s.push_back(Vec2((c + 0.5 * (r % 2) + 0.25) / columns, (r + 0.5) / rows));
      st.radius.push_back(0.47 + 0.02 * u(rng));
      st.v.push_back(0.5 * Vec2(u(rng), u(rng)));
      st.omega.push_back(0.0);
    }
  std::vector<std::uint32_t> order = protocol::spatial_order(st);
  if (!spatial) std::shuffle(order.begin(), order.end(), rng);
  return protocol::renumbered(st, order);
}

// The simulation of a state in a fixed cell, with a Verlet list of skin `skin` (inner skin:
// automatic, or `inner`; the skin itself: one level).
template <class Law, class Step>
auto sample_of(Law law, const protocol::State& st, double skin = 0.05,
               double inner = search::VerletList::automatic) {
  return Simulation<Law, Step, cell::Fixed, search::VerletList>(
      std::move(law), cell::Fixed(st.h), search::VerletList(skin, inner),
      protocol::to_particles<Law::produces_torque>(st), 0.02 * std::sqrt(pi * 0.2 / 1e4));
}

// lively_state's simulation, the list's skin 0.05 (inner skin: automatic, or `inner`; 0.05:
// one level, the lattice's neighbours listed from the start).
template <class Law, class Step>
auto lively_sample(Law law, int columns = 40, int rows = 50, bool spatial = true,
                   double inner = search::VerletList::automatic) {
  return sample_of<Law, Step>(std::move(law), lively_state(columns, rows, spatial), 0.05, inner);
}

template <class Sim>
void require_same_run(const Sim& a, const Sim& b) {
  BOOST_REQUIRE_EQUAL(a.steps(), b.steps());
  BOOST_REQUIRE(a.time() == b.time());
  const auto &p = a.particles(), &q = b.particles();
  for (std::size_t i = 0; i < p.size(); ++i) {
    BOOST_REQUIRE(p.s[i] == q.s[i]);
    BOOST_REQUIRE(p.v[i] == q.v[i]);
    BOOST_REQUIRE(p.f[i] == q.f[i]);
    if constexpr (Sim::rotating) {
      BOOST_REQUIRE(p.angular.omega[i] == q.angular.omega[i]);
      BOOST_REQUIRE(p.angular.torque[i] == q.angular.torque[i]);
    }
  }
  BOOST_REQUIRE(a.pairs().i == b.pairs().i);
  BOOST_REQUIRE(a.pairs().j == b.pairs().j);
  if constexpr (Sim::stores_history)
    for (std::size_t k = 0; k < a.pairs().size(); ++k)
      BOOST_REQUIRE_EQUAL(a.history()[k].u, b.history()[k].u);
  BOOST_REQUIRE(a.stress() == b.stress());
  BOOST_REQUIRE_EQUAL(a.deepest_contact().ratio, b.deepest_contact().ratio);
  BOOST_REQUIRE_EQUAL(a.deepest_contact().i, b.deepest_contact().i);
  BOOST_REQUIRE_EQUAL(a.search().builds(), b.search().builds());
}

template <class Step, class Law>
void waves_match_steps(Law law, int threads = 1) {
  // (80 x 64 discs: several of a wave's blocks, on each thread of a team)
  const auto sample = [&] { return lively_sample<Law, Step>(law, 80, 64); };
  // The same lattice squeezed by 8 %, every disc pressed into its six neighbours, with a list
  // of one level and twice the skin: contacts throughout, and a list that lasts long rounds.
  const auto pressed = [&] {
    auto st = lively_state(80, 64);
    st.h *= 0.92;
    return sample_of<Law, Step>(law, st, 0.1, 0.1);
  };
  // Both through runs of these lengths, the same state after each; the waved one's counts.
  const auto side_by_side = [&](auto& step_by_step, auto& waved, std::size_t levels,
                                std::initializer_list<std::size_t> runs) {
    waved.set_wavefront(levels);
    if (threads > 1) waved.set_threads(threads);
    for (std::size_t n : runs) {
      step_by_step.run(n);
      waved.run(n);
      require_same_run(step_by_step, waved);
    }
    const auto& c = waved.wave_counts();
    BOOST_TEST_MESSAGE(threads << " thread(s), " << levels << " levels: " << c.rounds
                               << " rounds as waves, " << c.undone << " undone; "
                               << waved.search().builds() << " list builds, "
                               << waved.pairs().size() << " entries");
    BOOST_TEST(waved.wave_levels() == levels);
    return c;
  };
  // (12: a team's automatic most)
  for (std::size_t levels : {2u, 3u, 8u, 12u}) {
    auto step_by_step = sample(), waved = sample();
    // runs of odd lengths: rounds cut short at a run's end, and a run of one step
    const auto c = side_by_side(step_by_step, waved, levels, {1u, 50u, 7u, 1u, 300u, 400u});
    // Not vacuous: rounds ran as waves, and rounds met a rebuild and were undone; the list
    // (the Verlet list's inner one, rebuilt from its candidates) spans several chunks and
    // blocks of discs.
    BOOST_TEST(c.rounds > 5u);
    BOOST_TEST(c.undone > 0u);
    BOOST_TEST(waved.search().candidate_builds() < waved.search().builds());
    BOOST_TEST(waved.pairs().size() > 8u * decltype(waved)::virial_chunk);
    BOOST_TEST(waved.particles().size() > 4u * decltype(waved)::wave_block);
  }
  // One thread's automatic most (Simulation::wave_max_levels, 40) in a pressed sample: a
  // round runs only where the list lasts wave_patience rounds, which the lively one's does
  // not. Then a kick, the same to both, makes the list's rebuilds fall inside rounds.
  auto step_by_step = pressed(), waved = step_by_step;
  side_by_side(step_by_step, waved, 40, {1u, 500u, 33u, 400u});
  for (auto* sim : {&step_by_step, &waved})
    for (auto& v : sim->particles().v) v *= 10.0;
  const auto c = side_by_side(step_by_step, waved, 40, {300u, 41u});
  BOOST_TEST(c.rounds > 5u);
  BOOST_TEST(c.undone > 0u);  // (rounds met rebuilds)
  BOOST_TEST(waved.pairs().size() > 8u * decltype(waved)::virial_chunk);
  std::size_t touching = 0;
  waved.for_each_contact([&](auto...) { ++touching; });
  BOOST_TEST_MESSAGE("pressed: " << touching << " contacts at the end");
  BOOST_TEST(touching > waved.particles().size());
}

}  // namespace

BOOST_AUTO_TEST_CASE_TEMPLATE(waves_are_the_step_by_step_run_bit_for_bit, Step, Steppers) {
  // One thread with several steps in flight (Simulation::set_wavefront): each disc and entry
  // goes through the same operations on the same values as step by step, whatever the
  // number of levels, the runs' lengths and the list's rebuilds (a round that meets one is
  // undone and stepped).
  waves_match_steps<Step>(frictional());
  contact::LinearFrictionless::Params frictionless;
  frictionless.normal = {1e4, 0.7};
  waves_match_steps<Step>(contact::LinearFrictionless(frictionless));
}

BOOST_AUTO_TEST_CASE_TEMPLATE(a_teams_waves_are_the_step_by_step_run_bit_for_bit, Step, Steppers) {
  // Two threads with several steps in flight, each sweeping its half of the discs (thread 1
  // downwards) and waiting for the other only where their halves meet: the same trajectory
  // as one thread step by step, rounds undone by rebuilds included.
  if (!parallel::available) {  // (built without OpenMP: a team is refused, not run alone)
    auto sim = lively_sample<contact::LinearFrictional, Step>(frictional());
    BOOST_CHECK_THROW(sim.set_threads(2), std::invalid_argument);
    return;
  }
  waves_match_steps<Step>(frictional(), 2);
  contact::LinearFrictionless::Params frictionless;
  frictionless.normal = {1e4, 0.7};
  waves_match_steps<Step>(contact::LinearFrictionless(frictionless), 2);
}

BOOST_AUTO_TEST_CASE(waves_are_chosen_for_large_samples_in_spatial_order) {
  // The default, automatic: one step at a time below Simulation::wave_trial_min (16384) discs
  // (the state in the caches); a setting of 0 or 1 is one at a time.
  using Law = contact::LinearFrictional;
  using Step = integrate::VelocityVerlet;
  auto sim = lively_sample<Law, Step>(frictional(), 40, 50, true, 0.05);
  using Sim = decltype(sim);
  BOOST_TEST(sim.wavefront() == Sim::automatic);
  BOOST_TEST(sim.wave_levels() == 1u);
  sim.run(20);
  BOOST_TEST(sim.wave_counts().rounds == 0u);
  sim.set_wavefront(0);
  BOOST_TEST(sim.wave_levels() == 1u);
  sim.set_wavefront(5);
  BOOST_TEST(sim.wave_levels() == 5u);
  sim.run(20);
  BOOST_TEST(sim.wave_counts().rounds == 4u);
  // Above, as many as keep a round's discs in the caches: each step trails the one before by
  // the list's widest entry, so fewer steps where rows of the spatial order are longer, and
  // none at all where the entries span the arrays (a mixed order).
  const auto widest = [](const auto& s) {  // (checked against the list itself)
    std::uint32_t w = 0;
    for (std::size_t k = 0; k < s.pairs().size(); ++k)
      w = std::max(w, s.pairs().j[k] - s.pairs().i[k]);
    BOOST_TEST(s.widest_entry() == w);
    return w;
  };
  const auto below = lively_sample<Law, Step>(frictional(), 125, 125, true, 0.05);
  BOOST_TEST_REQUIRE(below.particles().size() < Sim::wave_trial_min);
  BOOST_TEST(below.wave_levels() == 1u);
  const auto square = lively_sample<Law, Step>(frictional(), 300, 300, true, 0.05);
  const auto wide = lively_sample<Law, Step>(frictional(), 4500, 20, true, 0.05);
  const auto mixed = lively_sample<Law, Step>(frictional(), 300, 300, false, 0.05);
  BOOST_TEST_REQUIRE(square.particles().size() >= Sim::wave_min);
  BOOST_TEST_MESSAGE("widest entries: square " << widest(square) << ", wide " << widest(wide)
                                               << ", mixed " << widest(mixed));
  BOOST_TEST(widest(square) < widest(wide));
  BOOST_TEST(square.wave_levels() > wide.wave_levels());
  BOOST_TEST(wide.wave_levels() >= 2u);
  BOOST_TEST(square.wave_levels() <= 40u);  // (the most a round takes: wave_max_levels)
  BOOST_TEST(mixed.wave_levels() == 1u);
  BOOST_TEST(square.wave_levels() ==
             Sim::automatic_levels(square.particles().size(), widest(square), 1));
}

BOOST_AUTO_TEST_CASE(automatic_steps_in_flight_for_one_thread_and_a_team) {
  // The automatic choice against the sample's size, its list's widest entry and the team
  // (README, Scaling: 2-40 steps for one thread, at most 12 for a team of two, from 131072
  // discs on, none for a larger team), without building samples of 10^6 discs.
  using Sim = decltype(lively_sample<contact::LinearFrictional, integrate::VelocityVerlet>(
      frictional(), 4, 4, true, 0.05));
  const std::size_t million = 1000000;
  BOOST_TEST(Sim::automatic_levels(Sim::wave_trial_min - 1, 0, 1) == 1u);
  BOOST_TEST(Sim::automatic_levels(Sim::wave_trial_min, 0, 1) >= 2u);
  BOOST_TEST(Sim::automatic_levels(Sim::wave_min, 0, 2) == 1u);
  BOOST_TEST(Sim::automatic_levels(Sim::wave_min, 0, 3) == 1u);
  std::size_t one_before = 1000, two_before = 1000;
  bool one_capped = false, two_capped = false;
  for (std::uint32_t widest = 0; widest <= 64000; widest += 250) {
    const std::size_t one = Sim::automatic_levels(million, widest, 1);
    const std::size_t two = Sim::automatic_levels(million, widest, 2);
    BOOST_TEST((one == 1u || (one >= 2u && one <= 40u)));
    BOOST_TEST(two <= 12u);
    BOOST_TEST(one <= one_before);  // (wider entries: fewer steps)
    BOOST_TEST(two <= two_before);
    BOOST_TEST(Sim::automatic_levels(million, widest, 4) == 1u);
    one_capped = one_capped || one == 40u;
    two_capped = two_capped || two == 12u;
    one_before = one;
    two_before = two;
  }
  BOOST_TEST(one_capped);
  BOOST_TEST(two_capped);
  BOOST_TEST(one_before == 1u);  // (entries spanning 64000 discs: no room for a round)
  BOOST_TEST(two_before == 1u);
}

BOOST_AUTO_TEST_CASE(the_automatic_choice_times_both_ways_between_its_thresholds) {
  // From wave_trial_min to wave_min discs the automatic choice runs a round as waves and
  // wave_trial_burst rounds' steps one at a time in turn, timed, wave_trial_rounds runs of
  // each, then keeps the faster: whichever it takes, the trajectory is the step-by-step one
  // bit for bit.
  using Law = contact::LinearFrictional;
  using Step = integrate::VelocityVerlet;
  const auto calm = [] {
    auto sim = lively_sample<Law, Step>(frictional(), 130, 130, true, 0.05);
    for (auto& v : sim.particles().v) v *= 0.05;
    sim.restart();
    return sim;
  };
  auto step_by_step = calm(), automatic = calm();
  using Sim = decltype(automatic);
  BOOST_TEST_REQUIRE(automatic.particles().size() >= Sim::wave_trial_min);
  BOOST_TEST_REQUIRE(automatic.particles().size() < Sim::wave_min);
  BOOST_TEST(automatic.wave_levels() >= 2u);
  step_by_step.set_wavefront(0);
  const std::size_t trial =
      Sim::wave_trial_rounds * (1 + Sim::wave_trial_burst) * automatic.wave_levels();
  for (std::size_t n : {trial, std::size_t(37)}) {
    step_by_step.run(n);
    automatic.run(n);
    require_same_run(step_by_step, automatic);
  }
  const auto& c = automatic.wave_counts();
  BOOST_TEST_MESSAGE("the trial: " << automatic.wave_levels() << " steps in flight, " << c.rounds
                                   << " rounds as waves (" << c.undone << " undone), " << c.stepped
                                   << " stepped one at a time");
  BOOST_TEST(c.rounds >= Sim::wave_trial_rounds);
  BOOST_TEST(c.stepped >= Sim::wave_trial_rounds * Sim::wave_trial_burst);
  BOOST_TEST(step_by_step.wave_counts().rounds == 0u);
  BOOST_TEST(step_by_step.wave_counts().stepped == 0u);
}

BOOST_AUTO_TEST_CASE(force_sums_in_fixed_slots_are_the_loops_sums_bit_for_bit) {
  // From Simulation::fixed_slots_min discs on, a step one at a time sums each disc's forces in
  // fixed slots: its first gather_slots entries as i and as j, an empty slot reading a zero
  // entry, the rest in loops. Waves sum them in the loops alone. The trajectories are the
  // same bit for bit: where discs have more touching neighbours of each kind than there are
  // slots (a random overlapping sample, radii 0.7-1.1 at one disc per unit area: about ten
  // contacts a disc), and where discs have no entry at all (lively_state with the skin 0.05:
  // the gaps of its smaller discs are wider).
  using Law = contact::LinearFrictional;
  using Step = integrate::VelocityVerlet;
  for (const bool overlapping : {true, false}) {
    protocol::State st = lively_state(130, 130);
    if (overlapping) {
      std::mt19937_64 rng(11);
      std::uniform_real_distribution<double> u(0.0, 1.0);
      st.h << 130.0, 0.0, 0.0, 130.0;
      for (std::size_t i = 0; i < st.size(); ++i) {
        st.s[i] = Vec2(u(rng), u(rng));
        st.radius[i] = 0.7 + 0.4 * u(rng);
        st.v[i] = Vec2::Zero();
      }
      st = protocol::renumbered(st, protocol::spatial_order(st));
    } else {
      for (auto& v : st.v) v *= 0.05;  // (a calm sample: its list lasts, rounds run)
    }
    // (the overlapping discs move apart: a skin that lasts the runs)
    const double skin = overlapping ? 0.5 : 0.05;
    auto step_by_step = sample_of<Law, Step>(frictional(), st, skin, skin);
    auto waved = sample_of<Law, Step>(frictional(), st, skin, skin);
    using Sim = decltype(waved);
    BOOST_TEST_REQUIRE(st.size() >= Sim::fixed_slots_min);
    step_by_step.set_wavefront(0);
    waved.set_wavefront(4);
    step_by_step.run(1);
    waved.run(1);
    // (the slots' cases met: more contacts of each kind than slots, so that some are summed
    // past the slots, or no entry at all, every slot empty)
    std::size_t more = 0, none = 0;
    std::vector<std::size_t> as_i(st.size()), as_j(st.size()), entries(st.size());
    waved.for_each_contact([&](std::uint32_t i, std::uint32_t j, const Vec2&, const Vec2&) {
      ++as_i[i];
      ++as_j[j];
    });
    for (std::size_t k = 0; k < waved.pairs().size(); ++k) {
      ++entries[waved.pairs().i[k]];
      ++entries[waved.pairs().j[k]];
    }
    for (std::size_t d = 0; d < st.size(); ++d) {
      if (as_i[d] > Sim::gather_slots && as_j[d] > Sim::gather_slots) ++more;
      if (entries[d] == 0) ++none;
    }
    BOOST_TEST_MESSAGE((overlapping ? "overlapping: " : "lively: ")
                       << waved.pairs().size() << " entries, " << more
                       << " discs with more contacts of each kind than slots, " << none
                       << " with no entry");
    BOOST_TEST((overlapping ? more : none) > 1000u);
    for (std::size_t n : {40u, 9u}) {
      step_by_step.run(n);
      waved.run(n);
      require_same_run(step_by_step, waved);
    }
    BOOST_TEST(step_by_step.fixed_slot_sums());
    BOOST_TEST(waved.wave_counts().rounds >= 10u);
  }
  // Below the threshold, the loops one at a time too.
  auto small = lively_sample<Law, Step>(frictional());
  BOOST_TEST(!small.fixed_slot_sums());
}

BOOST_AUTO_TEST_CASE(waves_need_a_fixed_cell_and_a_block_rebuild_test) {
  auto sheared = sheared_sim(frictional());
  BOOST_TEST(!decltype(sheared)::wavefronts);
  BOOST_CHECK_THROW(sheared.set_wavefront(4), std::invalid_argument);
  sheared.set_wavefront(1);  // (one at a time: allowed, as is the automatic choice)
  sheared.set_wavefront(decltype(sheared)::automatic);
  BOOST_TEST(sheared.wave_levels() == 1u);
  using CellListSim = Simulation<contact::LinearFrictional, integrate::VelocityVerlet, cell::Fixed,
                                 search::CellList>;
  BOOST_TEST(!CellListSim::wavefronts);
  BOOST_TEST((Simulation<contact::LinearFrictional, integrate::VelocityVerlet, cell::Fixed,
                         search::VerletList>::wavefronts));
}

namespace {

// n discs of made-up state, every field different (Gear's passes read them all).
template <bool R>
void made_up_discs(Particles<R>& p, integrate::Gear3::Data<R>& d, std::size_t n) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const auto pair = [&] { return Vec2(u(rng), u(rng)); };
  for (std::size_t i = 0; i < n; ++i) p.add(pair(), 0.5 + 0.1 * u(rng), 1.0 + 0.2 * u(rng));
  for (std::size_t i = 0; i < n; ++i) {
    p.v[i] = pair(), p.f[i] = pair();
    if constexpr (R) p.angular.omega[i] = u(rng), p.angular.torque[i] = u(rng);
  }
  integrate::Gear3::initialise(p, d, 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    d.a[i] = pair(), d.b[i] = pair();
    if constexpr (R) d.angular.alpha[i] = u(rng), d.angular.beta[i] = u(rng);
  }
}

// The largest difference of the linear fields (s, v, a, b and, rotating, dr).
template <bool R>
double largest_difference(const Particles<R>& p, const integrate::Gear3::Data<R>& d,
                          const Particles<R>& q, const integrate::Gear3::Data<R>& e) {
  double m = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    for (const Vec2& x : {Vec2(p.s[i] - q.s[i]), Vec2(p.v[i] - q.v[i]), Vec2(d.a[i] - e.a[i]),
                          Vec2(d.b[i] - e.b[i])})
      m = std::max(m, x.template lpNorm<Eigen::Infinity>());
    if constexpr (R)
      m = std::max(m, (d.angular.dr[i] - e.angular.dr[i]).template lpNorm<Eigen::Infinity>());
  }
  return m;
}

// Gear's predict and correct (four discs to a vector with AVX-512, one at a time otherwise)
// against the scheme written out disc by disc, and the same bit for bit whatever ranges the
// discs are passed in (a team's blocks, a wave's: a group of four split between two).
template <bool R>
void gear_passes_match_the_scheme() {
  using integrate::Gear3;
  constexpr std::size_t n = 23;  // (not a multiple of the discs per vector)
  const double dt = 0.01, h2 = 0.5 * dt * dt, h3 = dt * dt * dt / 6.0;
  Mat2 h_inv;  // a sheared cell's: every entry counts
  h_inv << 0.9, 0.13, 0.02, 1.1;
  Particles<R> p;
  Gear3::Data<R> d;
  made_up_discs(p, d, n);
  Particles<R> want = p, parts = p;
  Gear3::Data<R> wd = d, pd = d;
  const Mat2 mr = (Gear3::c0 * 0.5 * dt * dt) * h_inv;
  for (std::size_t i = 0; i < n; ++i) {  // predict, then correct
    const Vec2 a0 = wd.a[i], b0 = wd.b[i];
    const Vec2 dr = dt * want.v[i] + h2 * a0 + h3 * b0;
    want.s[i] += h_inv * dr;
    want.v[i] += dt * a0 + h2 * b0;
    wd.a[i] = a0 + dt * b0;
    if constexpr (R) wd.angular.dr[i] = dr;
    const Vec2 da = want.inv_mass[i] * want.f[i] - wd.a[i];
    want.s[i] += mr * da;
    want.v[i] += (Gear3::c1 * 0.5 * dt) * da;
    wd.a[i] += Gear3::c2 * da;
    wd.b[i] += (3.0 * Gear3::c3 / dt) * da;
  }
  Gear3::predict(p, d, dt, h_inv);
  Gear3::correct(p, d, dt, h_inv);
  BOOST_TEST(largest_difference(p, d, want, wd) <= 1e-14);  // (values of order 1)
  const std::size_t cuts[] = {0, 3, 4, 9, 14, 21, n};
  for (std::size_t c = 0; c + 1 < std::size(cuts); ++c)
    Gear3::predict(parts, pd, dt, h_inv, NoDiscHook{}, DiscRange{cuts[c], cuts[c + 1]});
  for (std::size_t c = 0; c + 1 < std::size(cuts); ++c)
    Gear3::correct(parts, pd, dt, h_inv, NoDiscHook{}, DiscRange{cuts[c], cuts[c + 1]});
  BOOST_TEST(largest_difference(p, d, parts, pd) == 0.0);
}

// The same for Verlet's kick-drift and kick (particles.hpp).
template <bool R>
void verlet_passes_match_the_scheme() {
  using integrate::VelocityVerlet;
  constexpr std::size_t n = 23;
  const double dt = 0.01;
  Mat2 h_inv;
  h_inv << 0.9, 0.13, 0.02, 1.1;
  Particles<R> p;
  integrate::Gear3::Data<R> gear_fields;  // (made up too; Verlet reads none of them)
  made_up_discs(p, gear_fields, n);
  Particles<R> want = p, parts = p;
  for (std::size_t i = 0; i < n; ++i) {
    const Vec2 half = want.v[i] + (0.5 * dt * want.inv_mass[i]) * want.f[i];
    want.s[i] += (h_inv * dt) * half;
    want.v[i] = half + (0.5 * dt * want.inv_mass[i]) * want.f[i];
    if constexpr (R) {
      auto& a = want.angular;
      a.omega[i] += 2.0 * (0.5 * dt * a.inv_inertia[i] * a.torque[i]);
    }
  }
  VelocityVerlet::Data<R> d;
  VelocityVerlet::predict(p, d, dt, h_inv);
  VelocityVerlet::correct(p, d, dt, h_inv);
  double m = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    m = std::max({m, (p.s[i] - want.s[i]).template lpNorm<Eigen::Infinity>(),
                  (p.v[i] - want.v[i]).template lpNorm<Eigen::Infinity>()});
    if constexpr (R) m = std::max(m, std::abs(p.angular.omega[i] - want.angular.omega[i]));
  }
  BOOST_TEST(m <= 1e-14);
  const std::size_t cuts[] = {0, 3, 4, 9, 14, 21, n};
  for (std::size_t c = 0; c + 1 < std::size(cuts); ++c)
    VelocityVerlet::predict(parts, d, dt, h_inv, NoDiscHook{}, DiscRange{cuts[c], cuts[c + 1]});
  for (std::size_t c = 0; c + 1 < std::size(cuts); ++c)
    VelocityVerlet::correct(parts, d, dt, h_inv, NoDiscHook{}, DiscRange{cuts[c], cuts[c + 1]});
  BOOST_TEST((parts.s == p.s && parts.v == p.v));
  if constexpr (R) BOOST_TEST((parts.angular.omega == p.angular.omega));
}

// Which hook a pass called for which disc, in order, and the velocity each disc showed
// `corrected` (one disc at a time, or four in a vector: simd::Pairs4).
struct HookLog {
  std::vector<std::pair<char, std::size_t>> calls;
  std::vector<Vec2> seen;
  std::vector<simd::Moved4> moved;  // what `after` was shown of disc i's group (with AVX-512)
  std::vector<std::size_t> lane;    // and where disc i was in it (-1: not shown so)
};
struct LoggingHook {
  HookLog* log;
  char kind;
  void operator()(std::size_t i) const { log->calls.emplace_back(kind, i); }
  void operator()(std::size_t i, const Vec2& v) const {
    log->calls.emplace_back(kind, i);
    log->seen[i] = v;
  }
  template <class Group>
  void operator()(std::size_t i, const Group& g, const simd::Doubles& v) const {
    for (std::size_t l = 0; l < g.size(); ++l) (*this)(i + l, Vec2(v[2 * l], v[2 * l + 1]));
  }
  template <class Group>
  void operator()(std::size_t i, const Group& g, const simd::Moved4& m) const {
    for (std::size_t l = 0; l < g.size(); ++l) {
      (*this)(i + l);
      log->moved[i + l] = m;
      log->lane[i + l] = l;
    }
  }
};
// Whether disc i's values as `after` was shown them in a group are those the pass left.
template <bool R, class Data>
bool shown_as_stored(const HookLog& log, std::size_t i, const Particles<R>& p, const Data& d) {
  const simd::Moved4& m = log.moved[i];
  const std::size_t l = log.lane[i];
  const auto pair = [&](const simd::Doubles& x) { return Vec2(x[2 * l], x[2 * l + 1]); };
  bool ok = pair(m.s) == p.s[i] && pair(m.v) == p.v[i];
  if constexpr (R) {
    ok = ok && m.w[l] == p.angular.omega[i];
    if constexpr (requires { d.angular.dr; })
      ok = ok && pair(m.dr) == d.angular.dr[i] && m.dtheta[l] == d.angular.dtheta[i];
  }
  return ok;
}

// A step's correct and the next one's predict as one pass (gdem::FusesSteps, what the driver
// runs between steps), over the whole range and over ranges cut inside groups of four,
// against the two passes: the same bit for bit, every field. The two steps see the same
// made-up forces (what is compared is the passes' arithmetic, not the physics). The hooks:
// each disc of a range gets before, corrected (shown the velocity correct leaves) and after,
// once each and in that order.
template <class Step, bool R>
void fused_passes_match_the_passes(const char* name) {
  constexpr std::size_t n = 23;
  const double dt = 0.01;
  Mat2 h_inv;
  h_inv << 0.9, 0.13, 0.02, 1.1;
  Particles<R> p;
  integrate::Gear3::Data<R> gear;
  made_up_discs(p, gear, n);
  typename Step::template Data<R> d;
  if constexpr (std::is_same_v<Step, integrate::Gear3>) d = gear;
  const Particles<R> p0 = p;
  const auto d0 = d;
  constexpr bool in_groups = simd::transposes;  // (every stepper's vector pass)
  Step::predict(p, d, dt, h_inv);
  Step::correct(p, d, dt, h_inv);
  const std::vector<Vec2> corrected = p.v;
  Step::predict(p, d, dt, h_inv);
  Step::correct(p, d, dt, h_inv);
  const auto same = [&](const Particles<R>& q,
                        [[maybe_unused]] const typename Step::template Data<R>& e) {
    bool ok = q.s == p.s && q.v == p.v;
    if constexpr (R) ok = ok && q.angular.omega == p.angular.omega;
    if constexpr (std::is_same_v<Step, integrate::Gear3>) {
      ok = ok && e.a == d.a && e.b == d.b;
      if constexpr (R)
        ok = ok && e.angular.alpha == d.angular.alpha && e.angular.beta == d.angular.beta &&
             e.angular.dr == d.angular.dr && e.angular.dtheta == d.angular.dtheta;
    }
    return ok;
  };
  const std::vector<std::vector<std::size_t>> splits = {{0, n}, {0, 3, 4, 9, 14, 21, n}};
  for (const auto& cuts : splits) {
    const std::string what =
        std::string(name) + (R ? ", rotating, " : ", ") + std::to_string(cuts.size() - 1);
    Particles<R> q = p0;
    auto e = d0;
    HookLog log{{}, std::vector<Vec2>(n, Vec2::Constant(std::nan(""))), {}, {}};
    Step::predict(q, e, dt, h_inv);
    bool ordered = true, shown = true;
    for (std::size_t c = 0; c + 1 < cuts.size(); ++c) {
      log.calls.clear();
      log.moved.assign(n, simd::Moved4{});
      log.lane.assign(n, std::size_t(-1));
      Step::correct_predict(q, e, dt, h_inv, LoggingHook{&log, 'b'}, LoggingHook{&log, 'c'},
                            LoggingHook{&log, 'a'}, DiscRange{cuts[c], cuts[c + 1]});
      // each disc of the range: b, c, a once each, in that order; nothing else
      std::vector<std::string> order(n);
      for (const auto& [kind, i] : log.calls) order.at(i) += kind;
      for (std::size_t i = 0; i < n; ++i) {
        const bool inside = i >= cuts[c] && i < cuts[c + 1];
        ordered = ordered && order[i] == (inside ? "bca" : "");
        // after's group form (with AVX-512, where the pass takes four discs at a time) shows
        // each disc's values as they were stored
        if (inside && in_groups)
          shown = shown && log.lane[i] != std::size_t(-1) && shown_as_stored(log, i, q, e);
      }
    }
    Step::correct(q, e, dt, h_inv);
    BOOST_TEST(same(q, e), what << " ranges");
    BOOST_TEST(ordered, what << " ranges: hooks in order");
    BOOST_TEST(shown, what << " ranges: after's groups as stored");
    BOOST_TEST((log.seen == corrected), what << " ranges: corrected velocities");
  }
  BOOST_TEST(!same(p0, d0), name);  // (not vacuous: the two steps changed the state)
  BOOST_TEST((corrected != p0.v && corrected != p.v), name);
}

}  // namespace

// The kinetic stress sum_i m_i v_i (x) v_i (core/kinetic_stress.hpp) against the plain sum
// (rounding only), and the same bits whoever forms it: a team's blocks of whole chunks in any
// order, the discs one at a time or four to a vector (the two forms a pass shows them in).
BOOST_AUTO_TEST_CASE(kinetic_stress_is_the_same_sum_whoever_forms_it) {
  constexpr std::size_t n = 150;  // three chunks, the last one partial
  Particles<false> p;
  integrate::Gear3::Data<false> unused;
  made_up_discs(p, unused, n);
  Mat2 plain = Mat2::Zero();
  for (std::size_t i = 0; i < n; ++i) plain += p.mass[i] * p.v[i] * p.v[i].transpose();
  const Mat2 k = KineticStress::of(p);
  BOOST_TEST((k - plain).norm() <= 1e-14 * plain.norm());
  BOOST_TEST(plain.norm() > 1.0);
  BOOST_TEST(KineticStress::chunks(n) == 3u);
  KineticStress::Sums blocks(3), discs(3);
  KineticStress::add(p, DiscRange{128, n}, blocks.data() + 2, 2);  // (the last block first)
  KineticStress::add(p, DiscRange{0, 128}, blocks.data());
  BOOST_TEST((KineticStress::total(blocks.data(), 3) == k));
  KineticStress::Adder one_at_a_time(p.mass.data(), discs.data());
  for (std::size_t i = 0; i < n; ++i) one_at_a_time(i, p.v[i]);
  one_at_a_time.finish();
  BOOST_TEST((KineticStress::total(discs.data(), 3) == k));
  KineticStress::Sums fours(3);  // (portable vectors, as a build without AVX-512 sums them)
  for (std::size_t i = 0; i < n; i += 4) {
    auto& acc = fours[i / KineticStress::chunk];
    if (i + 4 <= n)
      KineticStress::add_four(acc, p.mass.data(), i, p.v[i].data());
    else
      for (std::size_t j = i; j < n; ++j) KineticStress::add_one(acc, p.mass.data(), j, p.v[j]);
  }
  BOOST_TEST((KineticStress::total(fours.data(), 3) == k));
  p.v[140].x() += 1.0;  // (a disc of the partial chunk counts)
  BOOST_TEST((KineticStress::of(p) != k));
}

BOOST_AUTO_TEST_CASE(fused_steppers_passes_are_their_two_passes_bit_for_bit) {
  fused_passes_match_the_passes<integrate::Gear3, true>("Gear3");
  fused_passes_match_the_passes<integrate::Gear3, false>("Gear3");
  fused_passes_match_the_passes<integrate::VelocityVerlet, true>("VelocityVerlet");
  fused_passes_match_the_passes<integrate::VelocityVerlet, false>("VelocityVerlet");
  fused_passes_match_the_passes<integrate::SymplecticEuler, true>("SymplecticEuler");
  fused_passes_match_the_passes<integrate::SymplecticEuler, false>("SymplecticEuler");
}

BOOST_AUTO_TEST_CASE(steppers_passes_match_their_schemes_whatever_the_ranges) {
  gear_passes_match_the_scheme<true>();
  gear_passes_match_the_scheme<false>();
  verlet_passes_match_the_scheme<true>();
  verlet_passes_match_the_scheme<false>();
}
