// gdem-bench: whole-run timing of one configuration on a saved state; prints one JSON line.
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "gdem/catalogue.hpp"
#include "gdem/core/minimum_image.hpp"
#include "gdem/io/atomic_file.hpp"
#include "gdem/measure/coordination.hpp"
#include "gdem/protocol/protocol.hpp"
#include "gdem/protocol/state.hpp"
#include "gdem/protocol/state_file.hpp"
#include "scene.hpp"

using namespace gdem;

namespace {

struct Options : gdem::bench::Settings {  // (and mu, kappa, zeta, dt_factor, skin, inertial)
  std::string state, dump, order = "sorted";
  int tile = 1, tile_y = 1;  // K x M copies (--tile K: K x K)
  std::string law = "frictional", integrator = "velocity_verlet", search = "verlet", cell = "fixed";
  long steps = 2000;
  long segments = 1;  // the timed steps as this many runs, each timed
  int threads = 1;
  long wavefront = -1;  // steps in flight (Simulation::set_wavefront; -1: automatic)
  double inner = search::VerletList::automatic;
};

[[noreturn]] void usage(const std::string& why) {
  std::fprintf(
      stderr,
      "%s\nusage: gdem-bench --state FILE [--tile K|KxM] [--order sorted|file|shuffled]\n"
      "  [--law frictional|frictionless]\n"
      "  [--integrator gear3|velocity_verlet|symplectic_euler] [--search verlet|cell]\n"
      "  [--cell fixed|shear] [--steps S] [--threads 1] [--wavefront auto|L] [--mu MU]\n"
      "  [--kappa K] [--zeta Z] [--dt-factor F] [--skin D] [--inner-skin D|auto]\n"
      "  [--inertial-number I] [--segments K] [--dump FILE]\n"
      "Runs S steps from the state (a gdem state or a LAMMPS data file; tiled K x K: N K^2\n"
      "discs, the same packing; KxM: K along the cell's first side, M along its second, a\n"
      "strip where K != M) and prints {particle_steps_per_second, steps, wall_seconds,\n"
      "contacts, peak_rss_mb, ...}. --dump FILE first writes, from a separate run, the forces\n"
      "and torques after step 1 and the positions after step 100 (JSON, for comparisons).\n"
      "--order: the discs in spatial order (the default: rows of cells one mean diameter\n"
      "high, 0.6 of one from 32768 discs on, as the protocol runner sorts them at every\n"
      "stage: protocol::spatial_order), in the file's (tiled) order, or\n"
      "shuffled at random (a long-mixed sample). --wavefront L: L steps in flight at once on\n"
      "one thread or two (a fixed cell and the Verlet list; the same trajectory; 0: one at a "
      "time;\n"
      "auto, the default: the library's choice for N, Simulation::set_wavefront).\n"
      "--inner-skin: the skin of the list the Verlet list evaluates, filtered from its\n"
      "candidates within --skin (auto, the default: chosen from the lists' lives; equal to\n"
      "--skin: one level, a plain Verlet list). --segments K: the S steps as K runs of S/K,\n"
      "each timed; adds the median and the 10th and 90th percentiles of their speeds, which\n"
      "a few runs stalled by the machine (a virtual CPU taken away for milliseconds) do not\n"
      "move as they move the whole run's. --dt-factor F: dt = F sqrt(m_min / kN), at most\n"
      "the stepper's bound at --zeta in a dense packing (integrate/stability.hpp).\n",
      why.c_str());
  std::exit(2);
}

Options parse(int argc, char** argv) {
  Options o;
  for (int k = 1; k < argc; ++k) {
    const std::string a = argv[k];
    if (a == "-h" || a == "--help") usage("gdem-bench");
    if (k + 1 >= argc) usage("missing value after " + a);
    const std::string v = argv[++k];
    auto num = [&] {
      char* end = nullptr;
      const double x = std::strtod(v.c_str(), &end);
      if (end == v.c_str() || *end) usage("not a number: " + a + " " + v);
      return x;
    };
    if (a == "--state")
      o.state = v;
    else if (a == "--dump")
      o.dump = v;
    else if (a == "--tile") {
      // K (K x K copies) or KxM (K along the cell's first side, M along its second)
      char* end = nullptr;
      const long kx = std::strtol(v.c_str(), &end, 10);
      const long ky = *end == 'x' ? std::strtol(end + 1, &end, 10) : kx;
      if (end == v.c_str() || *end) usage("not K or KxM: --tile " + v);
      o.tile = int(std::clamp(kx, 0L, 1L << 20));
      o.tile_y = int(std::clamp(ky, 0L, 1L << 20));
    } else if (a == "--order")
      o.order = v;
    else if (a == "--law")
      o.law = v;
    else if (a == "--integrator")
      o.integrator = v;
    else if (a == "--search")
      o.search = v;
    else if (a == "--cell")
      o.cell = v;
    else if (a == "--steps")
      o.steps = long(num());
    else if (a == "--segments")
      o.segments = long(num());
    else if (a == "--threads")
      o.threads = int(num());
    else if (a == "--wavefront")
      o.wavefront = v == "auto" ? -1 : long(num());
    else if (a == "--mu")
      o.mu = num();
    else if (a == "--kappa")
      o.kappa = num();
    else if (a == "--zeta")
      o.zeta = num();
    else if (a == "--dt-factor")
      o.dt_factor = num();
    else if (a == "--skin")
      o.skin = num();
    else if (a == "--inner-skin")
      o.inner = v == "auto" ? search::VerletList::automatic : num();
    else if (a == "--inertial-number")
      o.inertial = num();
    else
      usage("unknown option " + a);
  }
  if (o.state.empty()) usage("--state is required");
  if (o.tile < 1 || o.tile_y < 1 || o.steps < 1) usage("--tile and --steps must be positive");
  if (o.segments < 1 || o.segments > o.steps || o.steps % o.segments != 0)
    usage("--segments must divide --steps");
  if (o.threads < 1) usage("--threads must be at least 1");
  if (o.wavefront < -1) usage("--wavefront must be auto, 0 or more");
  if (o.law != "frictional" && o.law != "frictionless") usage("bad --law " + o.law);
  if (o.cell != "fixed" && o.cell != "shear") usage("bad --cell " + o.cell);
  if (o.search != "verlet" && o.search != "cell") usage("bad --search " + o.search);
  if (o.order != "file" && o.order != "shuffled" && o.order != "sorted")
    usage("bad --order " + o.order);
  if (o.integrator != "gear3" && o.integrator != "velocity_verlet" &&
      o.integrator != "symplectic_euler")
    usage("bad --integrator " + o.integrator);
  if (!(o.dt_factor > 0.0)) usage("--dt-factor must be positive");
  if (o.zeta >= 0.0 && o.zeta <= 1.0) {  // (another zeta the law refuses)
    // a time step past the stepper's bound in a dense packing blows up: refused, not timed
    using protocol::Integrator;
    const double bound =
        protocol::max_dt_factor(o.integrator == "gear3"             ? Integrator::gear3
                                : o.integrator == "velocity_verlet" ? Integrator::velocity_verlet
                                                                    : Integrator::symplectic_euler,
                                o.zeta);
    if (o.dt_factor > bound) {
      char m[200];
      std::snprintf(m, sizeof m,
                    "--dt-factor %g is past %s's stability bound %.3g at zeta %g "
                    "(integrate/stability.hpp): the run would blow up",
                    o.dt_factor, o.integrator.c_str(), bound, o.zeta);
      usage(m);
    }
  }
  return o;
}

// The state repeated K x M times (K along the cell's first side, M along its second): an
// exact periodic copy (same contacts per disc).
protocol::State tiled(const protocol::State& s, int k, int m) {
  if (k == 1 && m == 1) return s;
  protocol::State t;
  t.density = s.density;
  t.h = s.h;
  t.h.col(0) *= double(k);
  t.h.col(1) *= double(m);
  for (int a = 0; a < k; ++a)
    for (int b = 0; b < m; ++b)
      for (std::size_t i = 0; i < s.size(); ++i) {
        t.radius.push_back(s.radius[i]);
        t.s.push_back(Vec2((s.s[i].x() + a) / double(k), (s.s[i].y() + b) / double(m)));
        t.v.push_back(s.v[i]);
        t.omega.push_back(s.omega[i]);
      }
  return t;
}

// The discs renumbered: shuffled at random (a long-mixed sample), or in spatial order
// (protocol::spatial_order, what the protocol runner does at every stage).
protocol::State reordered(const protocol::State& s, const std::string& order) {
  if (order == "sorted") return protocol::renumbered(s, protocol::spatial_order(s));
  if (order != "shuffled") return s;
  std::vector<std::uint32_t> perm(s.size());
  for (std::size_t i = 0; i < perm.size(); ++i) perm[i] = std::uint32_t(i);
  std::mt19937_64 rng(7);
  std::shuffle(perm.begin(), perm.end(), rng);
  return protocol::renumbered(s, perm);
}

// This process's peak resident set: Linux's VmHWM, where getrusage's ru_maxrss would also
// count the parent's peak before exec (a Python driver's ~18 MB); ru_maxrss elsewhere.
double peak_rss_mb() {
  if (std::FILE* f = std::fopen("/proc/self/status", "r")) {
    char line[256];
    long kb = -1;
    while (std::fgets(line, sizeof line, f))
      if (std::sscanf(line, "VmHWM: %ld kB", &kb) == 1) break;
    std::fclose(f);
    if (kb >= 0) return double(kb) / 1024.0;
  }
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return double(u.ru_maxrss) / 1024.0;
}

template <class Law, class Step, class Cell, class Search>
nlohmann::json bench(const Options& o, const protocol::State& st, Cell cell, Search search) {
  const auto prm = gdem::bench::law_params<Law>(o.kappa, o.zeta, o.mu);
  const double dt = gdem::bench::time_step(st, o.dt_factor, o.kappa);
  using Sim = Simulation<Law, Step, Cell, Search>;
  const std::size_t waves = o.wavefront < 0 ? Sim::automatic : std::size_t(o.wavefront);
  if (!o.dump.empty()) {
    // Forces after the first step and positions after the hundredth, from the state.
    Sim check(Law(prm), cell, search, protocol::to_particles<Law::produces_torque>(st), dt);
    check.set_threads(o.threads);
    if constexpr (Sim::wavefronts) check.set_wavefront(waves);
    check.step();
    nlohmann::json d;
    std::vector<double> fx, fy, tq, x, y;
    const auto& p = check.particles();
    for (std::size_t i = 0; i < p.size(); ++i) {
      fx.push_back(p.f[i].x());
      fy.push_back(p.f[i].y());
      if constexpr (Sim::rotating) tq.push_back(p.angular.torque[i]);
    }
    std::vector<double> scale(p.size(), 0.0);  // sum of |contact force| per disc
    check.for_each_contact([&](std::size_t i, std::size_t j, const Vec2&, const Vec2& f) {
      scale[i] += f.norm();
      scale[j] += f.norm();
    });
    d["step1"] = {{"fx", fx},
                  {"fy", fy},
                  {"torque", tq},
                  {"force_scale", scale},
                  {"contacts", measure::coordination(check).contacts}};
    check.run(99);
    for (std::size_t i = 0; i < p.size(); ++i) {
      const Vec2 r = check.cell().h() * Vec2(wrap_unit(p.s[i].x()), wrap_unit(p.s[i].y()));
      x.push_back(r.x());
      y.push_back(r.y());
    }
    d["step100"] = {{"x", x}, {"y", y}};
    d["dt"] = dt;
    io::write_atomically(o.dump, d.dump() + "\n");
  }
  Sim sim(Law(prm), std::move(cell), std::move(search),
          protocol::to_particles<Law::produces_torque>(st), dt);
  sim.set_threads(o.threads);  // an OpenMP build; otherwise more than 1 is refused
  if constexpr (Sim::wavefronts) sim.set_wavefront(waves);
  sim.run(std::size_t(std::min<long>(o.steps / 10 + 1, 200)));  // warm up
  // the list's builds in the timed run (a search that counts them: the Verlet list)
  auto builds = [&]() -> long {
    if constexpr (requires { sim.search().builds(); })
      return long(sim.search().builds());
    else
      return -1;
  };
  const long built = builds();
  const auto clock = [] { return std::chrono::steady_clock::now(); };
  const auto seconds = [](auto a, auto b) { return std::chrono::duration<double>(b - a).count(); };
  const std::size_t per_segment = std::size_t(o.steps / o.segments);
  std::vector<double> segment_speed;  // particle-steps per second of each segment
  const auto t0 = clock();
  for (long k = 0; k < o.segments; ++k) {
    const auto s0 = clock();
    sim.run(per_segment);
    segment_speed.push_back(double(per_segment) * double(st.size()) / seconds(s0, clock()));
  }
  const double wall = seconds(t0, clock());
  std::sort(segment_speed.begin(), segment_speed.end());
  const auto percentile = [&](double q) {  // (the nearest rank)
    return segment_speed[std::size_t(q * double(segment_speed.size() - 1) + 0.5)];
  };
  const auto c = measure::coordination(sim);
  nlohmann::json inner = nullptr;  // (the Verlet list's: the skin of the list it evaluates)
  if constexpr (requires { sim.search().inner_skin(); }) inner = sim.search().inner_skin();
  return {{"particle_steps_per_second", double(o.steps) * double(st.size()) / wall},
          {"list_entries", sim.pairs().size()},
          {"widest_entry", sim.widest_entry()},
          {"inner_skin", inner},
          {"steps", o.steps},
          {"segments", o.segments},
          {"segment_particle_steps_per_second",
           {{"median", percentile(0.5)}, {"p10", percentile(0.1)}, {"p90", percentile(0.9)}}},
          {"wall_seconds", wall},
          {"rebuilds", built < 0 ? nlohmann::json(nullptr) : nlohmann::json(builds() - built)},
          {"contacts", c.contacts},
          {"particles", st.size()},
          {"peak_rss_mb", peak_rss_mb()},
          {"law", o.law},
          {"integrator", o.integrator},
          {"search", o.search},
          {"cell", o.cell},
          {"threads", o.threads},
          {"disc_shares", sim.disc_split().shares()},
          {"entry_shares", sim.entry_split().shares()},
          {"wavefront", sim.wave_levels()},
          {"wave_rounds", sim.wave_counts().rounds},
          {"wave_rounds_undone", sim.wave_counts().undone},
          {"wave_rounds_stepped", sim.wave_counts().stepped},
          {"order", o.order},
          {"dt", dt}};
}

template <class Law, class Step>
nlohmann::json with_cell(const Options& o, const protocol::State& st) {
  auto go = [&](auto cell) {
    if (o.search == "verlet")
      return bench<Law, Step>(o, st, std::move(cell), search::VerletList(o.skin, o.inner));
    return bench<Law, Step>(o, st, std::move(cell), search::CellList{});
  };
  if (o.cell == "fixed") return go(cell::Fixed(st.h));
  return go(gdem::bench::simple_shear_cell(st, o.inertial));
}

template <class Law>
nlohmann::json with_stepper(const Options& o, const protocol::State& st) {
  if (o.integrator == "gear3") return with_cell<Law, integrate::Gear3>(o, st);
  if (o.integrator == "velocity_verlet") return with_cell<Law, integrate::VelocityVerlet>(o, st);
  if (o.integrator == "symplectic_euler") return with_cell<Law, integrate::SymplecticEuler>(o, st);
  usage("bad --integrator " + o.integrator);
}

}  // namespace

int main(int argc, char** argv) {
  const Options o = parse(argc, argv);
  try {
    const auto st = reordered(tiled(protocol::read_state(o.state), o.tile, o.tile_y), o.order);
    const auto out = o.law == "frictional" ? with_stepper<contact::LinearFrictional>(o, st)
                                           : with_stepper<contact::LinearFrictionless>(o, st);
    std::printf("%s\n", out.dump().c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "gdem-bench: error: %s\n", e.what());
    return 1;
  }
}
