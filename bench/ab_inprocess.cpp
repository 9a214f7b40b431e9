// The driver of bench/ab_inprocess.py: two builds of the step loop in one process, on the same
// state, timed in alternate blocks of steps. A is `SimulationBase` (the baseline revision's
// simulation.hpp, renamed by the script), B the working tree's `Simulation` (or, for the
// control, SimulationBase again). Blocks of a few hundred steps, A then B, so that each pair of
// timings sees the same moment of the machine; the result is the median of the pairs' B/A.
// One thread against a team (THREADS_A 1, THREADS_B > 1): A on each CPU in turn, the faster.
//
//   ab-inprocess STATE PAIRS BLOCK THREADS_A THREADS_B
//   (built with -DAB_CELL_SHEAR, -DAB_CELL_B_FIXED or -DAB_CELL_B_SHEAR, -DAB_FRICTIONLESS,
//   -DAB_GEAR3, -DAB_CONTROL)
#include <sched.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <vector>

#include "ab_base_simulation.hpp"  // (the script's: SimulationBase, after gdem/simulation.hpp)
#include "gdem/catalogue.hpp"
#include "gdem/protocol/protocol.hpp"
#include "gdem/protocol/state.hpp"
#include "gdem/protocol/state_file.hpp"
#include "scene.hpp"

using namespace gdem;

#ifdef AB_FRICTIONLESS
using Law = contact::LinearFrictionless;
#else
using Law = contact::LinearFrictional;
#endif
#ifdef AB_GEAR3
using Step = integrate::Gear3;
#else
using Step = integrate::VelocityVerlet;
#endif
#ifdef AB_CELL_SHEAR  // (A's cell; B's the same unless AB_CELL_B_FIXED or AB_CELL_B_SHEAR)
using CellA = cell::Controlled;
#else
using CellA = cell::Fixed;
#endif
#if defined(AB_CELL_B_SHEAR)
using CellB = cell::Controlled;
#elif defined(AB_CELL_B_FIXED)
using CellB = cell::Fixed;
#else
using CellB = CellA;
#endif
#ifdef AB_CONTROL
template <class... P>
using Candidate = SimulationBase<P...>;
#else
template <class... P>
using Candidate = Simulation<P...>;
#endif

int main(int argc, char** argv) {
  if (argc != 6) {
    std::fprintf(stderr, "usage: ab-inprocess STATE PAIRS BLOCK THREADS_A THREADS_B\n");
    return 2;
  }
  const int pairs = std::atoi(argv[2]), block = std::atoi(argv[3]);
  const int threads_a = std::atoi(argv[4]), threads_b = std::atoi(argv[5]);
  protocol::State st = protocol::read_state(argv[1]);
  st = protocol::renumbered(st, protocol::spatial_order(st));  // (as gdem-bench's default)
  const gdem::bench::Settings set;                             // (gdem-bench's defaults)
  const auto prm = gdem::bench::law_params<Law>(set.kappa, set.zeta, set.mu);
  const double dt = gdem::bench::time_step(st, set.dt_factor, set.kappa);
  const auto make_cell = [&]<class Cell>(Cell*) {
    if constexpr (Cell::deforming)
      return gdem::bench::simple_shear_cell(st, set.inertial);
    else
      return Cell(st.h);
  };
  using VL = search::VerletList;
  using Base = SimulationBase<Law, Step, CellA, VL>;
  const auto make_base = [&] {
    return std::make_unique<Base>(Law(prm), make_cell((CellA*)nullptr), VL(set.skin, VL::automatic),
                                  protocol::to_particles<Law::produces_torque>(st), dt);
  };
  Candidate<Law, Step, CellB, VL> b(Law(prm), make_cell((CellB*)nullptr),
                                    VL(set.skin, VL::automatic),
                                    protocol::to_particles<Law::produces_torque>(st), dt);
  b.set_threads(threads_b);
  b.run(200);  // (warm up; a team's threads are made here, free to run on every CPU)
  // One thread against a team: A is timed on each CPU of the process in turn (one simulation
  // per CPU, the calling thread pinned), and the faster CPU's time counts: the CPUs of these
  // VMs run at different speeds at the same moment.
  cpu_set_t all;
  sched_getaffinity(0, sizeof all, &all);
  std::vector<int> cpus;
  if (threads_a == 1 && threads_b > 1) {
    for (int c = 0; c < CPU_SETSIZE; ++c)
      if (CPU_ISSET(c, &all)) cpus.push_back(c);
  } else {
    cpus.push_back(-1);  // (not pinned: the process's own CPUs)
  }
  std::vector<std::unique_ptr<Base>> a;
  for (std::size_t c = 0; c < cpus.size(); ++c) {
    a.push_back(make_base());
    a.back()->set_threads(threads_a);
    a.back()->run(200);
  }
  const auto pin = [&](int cpu) {
    cpu_set_t one;
    CPU_ZERO(&one);
    CPU_SET(cpu, &one);
    sched_setaffinity(0, sizeof one, cpu < 0 ? &all : &one);
  };
  const auto now = [] { return std::chrono::steady_clock::now(); };
  const auto seconds = [](auto t0, auto t1) {
    return std::chrono::duration<double>(t1 - t0).count();
  };
  std::vector<double> ratio;  // B's speed over A's, per pair of blocks
  for (int k = 0; k < pairs; ++k) {
    double ta = 1e300;
    for (std::size_t c = 0; c < cpus.size(); ++c) {
      pin(cpus[c]);
      const auto t0 = now();
      a[c]->run(std::size_t(block));
      ta = std::min(ta, seconds(t0, now()));
    }
    pin(-1);
    const auto t1 = now();
    b.run(std::size_t(block));
    ratio.push_back(ta / seconds(t1, now()));
  }
  double apart = 0.0;  // (the largest difference of a disc's reduced position, A's and B's)
  for (std::size_t i = 0; i < b.particles().size(); ++i)
    apart = std::max(apart, (a[0]->particles().s[i] - b.particles().s[i]).cwiseAbs().maxCoeff());
  std::sort(ratio.begin(), ratio.end());
  const auto at = [&](double q) { return ratio[std::size_t(q * double(ratio.size() - 1) + 0.5)]; };
  std::printf(
      "{\"b_over_a\": %.4f, \"p25\": %.4f, \"p75\": %.4f, \"pairs\": %d, \"block\": %d, "
      "\"threads\": [%d, %d], \"particles\": %zu, \"same_trajectory\": %s, "
      "\"largest_position_difference\": %.3g}\n",
      at(0.5), at(0.25), at(0.75), pairs, block, threads_a, threads_b, st.size(),
      apart == 0.0 ? "true" : "false", apart);
}
