// Runs a protocol stage by stage, switching compiled configuration where a stage needs it
// and carrying the state over, and writes summary.json, one CSV per stage and the state.
#pragma once

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

#include "gdem/catalogue.hpp"
#include "gdem/io/atomic_file.hpp"
#include "gdem/io/progress.hpp"
#include "gdem/io/vtk.hpp"
#include "gdem/measure/inertial_number.hpp"
#include "gdem/prep/agitate.hpp"
#include "gdem/prep/cell_damping.hpp"
#include "gdem/prep/equilibrium.hpp"
#include "gdem/prep/lattice.hpp"
#include "gdem/protocol/checkpoint.hpp"
#include "gdem/protocol/lammps_data.hpp"
#include "gdem/protocol/protocol.hpp"
#include "gdem/protocol/state.hpp"
#include "gdem/protocol/state_file.hpp"
#include "gdem/protocol/time_series.hpp"

namespace gdem::protocol {

/// The first state of a protocol: the saved state it names, or none (a lattice stage makes it).
/// A state file that cannot be read is named by the protocol's key that gave it, and so is
/// one whose cell a compress or shear stage cannot take: a controlled cell's first side lies
/// along x (h[1][0] = 0: cell::Controlled), which no stage changes.
inline State initial_state(const Protocol& p) {
  if (!p.particles.from) return {};
  const std::string key = p.particles.after.empty() ? "$.particles.from" : "$.particles.after";
  State st;
  try {
    st = read_state(*p.particles.from);
  } catch (const io::InputError& e) {
    if (p.particles.after.empty()) throw io::InputError(key, e.what());
    throw io::InputError(key,
                         "the run \"" + p.particles.after + "\" has no final state: " + e.what());
  }
  const auto controlled = [](const Stage& s) { return s.type == "compress" || s.type == "shear"; };
  if (st.h(1, 0) != 0.0 && std::any_of(p.stages.begin(), p.stages.end(), controlled)) {
    throw io::InputError(key, p.particles.from->string() + ": h[1][0] is " +
                                  io::JsonObject::num(st.h(1, 0)) +
                                  ", but a compress or shear stage needs the cell's first side "
                                  "along x (h[1][0] = 0, as in LAMMPS's triclinic box): rotate "
                                  "the sample first");
  }
  return st;
}

/// The time step of a protocol's stages on a state of discs: dt_factor sqrt(m_min / kN).
inline double time_step(const Protocol& p, const State& st) {
  const double r_min = *std::min_element(st.radius.begin(), st.radius.end());
  return p.dt_factor * std::sqrt(st.density * pi * r_min * r_min / p.model.kn());
}

/// Runs the stages of `p` from `state`, writing into `out` (which must exist).
/// Stage by stage: lattice (S0), shake (S1, S4: fixed cell), compress (S2, S5: isotropic,
/// stress-controlled cell), dilate (S3), shear (simple shear at constant sigma_n), save.
/// Each stage with mu = 0 runs the frictionless configuration (no springs, no spins are
/// integrated: the spins are kept unchanged in the state), mu > 0 the frictional one.
template <class Step, class Search>
class Runner {
 public:
  /// `source` is the protocol's document and the directory its relative paths start from,
  /// {"protocol": ..., "base_dir": ...}: given, the run writes checkpoints to
  /// out/checkpoint.json (every `checkpoint_every_seconds`, at each stage's end, and when
  /// SIGINT or SIGTERM asks it to stop: see stop_on_signals); null, it writes none.
  Runner(const Protocol& p, std::filesystem::path out, nlohmann::json source = nullptr)
      : p_(p), out_(std::move(out)), source_(std::move(source)) {}

  /// Runs every stage; returns the summary (also written to out/summary.json). Throws on
  /// errors. `converged()` tells whether every compression reached its equilibrium rule.
  nlohmann::json run(State state) {
    st_ = std::move(state);
    summary_ = {{"gdem", "0.1.0"}, {"stages", nlohmann::json::array()}};
    write_checkpoint(0, nullptr);
    return run_from(0);
  }

  /// Continues the run a checkpoint (read_checkpoint) describes: the stages it finished are
  /// not run again, the one it was in continues from the saved step, bit for bit.
  nlohmann::json resume(const nlohmann::json& ck) {
    const std::string where = checkpoint_path(out_).string() + ": $";
    summary_ = ck.at("summary");
    const auto& k = ck.at("stage");
    if (!k.is_number_unsigned() || k.get<std::size_t>() > p_.stages.size() ||
        !summary_.is_object() || !summary_.contains("stages") || !summary_["stages"].is_array() ||
        summary_["stages"].size() != k.get<std::size_t>())
      throw io::InputError(where + ".stage", "does not match the protocol or the summary");
    // Before a lattice stage there are no discs yet: the lattice makes them.
    if (k.get<std::size_t>() == 0 && p_.stages.front().type == "lattice")
      st_ = State{};
    else
      st_ = state_from_json(ck.at("state"), where + ".state");
    const auto converged = ck.value("converged", nlohmann::json(true));
    if (!converged.is_boolean())
      throw io::InputError(where + ".converged", "must be true or false");
    converged_ = converged.get<bool>();
    snapshots_.clear();
    for (const auto& s : ck.value("snapshots", nlohmann::json::array())) {
      if (!s.is_array() || s.size() != 2 || !s[0].is_number() || !s[1].is_string())
        throw io::InputError(where + ".snapshots", "expected [[time, name]...]");
      snapshots_.push_back({s[0].get<double>(), s[1].get<std::string>()});
    }
    resume_ = ck.value("stage_state", nlohmann::json());
    return run_from(k.get<std::size_t>());
  }

  bool converged() const { return converged_; }

 private:
  nlohmann::json run_from(std::size_t first) {
    for (std::size_t k = first; k < p_.stages.size(); ++k) {
      const auto& stage = p_.stages[k];
      index_ = k;
      // Discs near in space near in memory (cache locality, and a team of threads shares only
      // its blocks' edges); a state already in this order keeps it (so a resumed stage starts
      // from the same numbering).
      st_ = renumbered(st_, spatial_order(st_));
      last_good_ = st_;
      last_good_step_ = 0;
      wall_before_ = 0.0;
      next_snapshot_ = p_.snapshot_every_steps;
      t0_ = std::chrono::steady_clock::now();
      nlohmann::json entry;
      try {
        entry = std::visit([&](const auto& spec) { return run_stage(stage, spec); }, stage.spec);
      } catch (const std::invalid_argument& e) {
        // A state the configuration refuses (a cell grown too small for its discs, ...).
        write_state(out_ / "last_good_state.json", last_good_);
        throw std::runtime_error("stage '" + stage.name + "': " + e.what() +
                                 ". The last good state is in last_good_state.json");
      } catch (const BlowUp& e) {
        // From the health check, or from a policy in the middle of a step (the cell).
        write_state(out_ / "last_good_state.json", last_good_);
        std::ostringstream m;
        m << "stage '" << stage.name << "': " << e.what() << ". The last good state (time "
          << last_good_.time << ") is in last_good_state.json";
        throw BlowUp(m.str());
      }
      resume_ = nullptr;
      const double wall = stage_wall();
      const double steps = entry.value("steps", 0.0);
      entry["name"] = stage.name;
      entry["type"] = stage.type;
      entry["wall_seconds"] = wall;
      entry["particle_steps_per_second"] = wall > 0.0 ? steps * double(st_.size()) / wall : 0.0;
      summary_["stages"].push_back(entry);
      io::write_atomically(out_ / "summary.json", summary_.dump(2) + "\n");
      write_checkpoint(k + 1, nullptr);
      if (const int sig = stop_requested())
        throw Interrupted(sig, "stopped after stage '" + stage.name + "'");
    }
    write_state(out_ / "state.json", st_);
    summary_["final_state"] = "state.json";
    summary_["converged"] = converged_;
    io::write_atomically(out_ / "summary.json", summary_.dump(2) + "\n");
    std::filesystem::remove(checkpoint_path(out_));
    return summary_;
  }

  double stage_wall() const {
    return wall_before_ +
           std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
  }

  // The checkpoint: the protocol, the stage to continue, the summary so far, the state at
  // that stage's start and, inside a stage, what it needs to go on (`stage_state`).
  void write_checkpoint(std::size_t stage, nlohmann::json stage_state) {
    if (source_.is_null()) return;
    const nlohmann::json ck = {{"format", "gdem-checkpoint"},
                               {"version", 1},
                               {"protocol", source_.at("protocol")},
                               {"base_dir", source_.at("base_dir")},
                               {"stage", stage},
                               {"summary", summary_},
                               {"converged", converged_},
                               {"state", to_json(st_)},
                               {"snapshots", snapshot_list()},
                               {"stage_state", std::move(stage_state)}};
    io::write_atomically(checkpoint_path(out_), ck.dump() + "\n");
    last_checkpoint_ = std::chrono::steady_clock::now();
  }

  // The most steps between two safe points inside a stage's loop (a shear's rows and a
  // compression's checks may be millions of steps apart).
  static constexpr std::size_t safe_point_steps = 500;

  // A point of a stage's loop where its whole state is `sim`, `ts` and what `loop()`
  // returns: writes a checkpoint there if one is due or a signal asked the run to stop
  // (then throws Interrupted).
  template <class S, class Loop>
  void safe_point(S& sim, const TimeSeries& ts, const Stage& stage, Loop&& loop) {
    if (p_.snapshot_every_steps && sim.steps() >= next_snapshot_) snapshot(sim, stage);
    const int sig = stop_requested();
    const double since =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - last_checkpoint_).count();
    if (source_.is_null() || (sig == 0 && since < p_.checkpoint_every_seconds)) return;
    io::SaveArchive ar;
    sim.visit_state(ar);
    write_checkpoint(index_, {{"simulation", ar.json()},
                              {"series", ts.to_json()},
                              {"loop", loop()},
                              {"wall_seconds", stage_wall()}});
    if (sig)
      throw Interrupted(
          sig, "stopped in stage '" + stage.name + "' at step " + std::to_string(sim.steps()));
  }

  // On a resumed run's first stage: loads the simulation and the time series the checkpoint
  // saved and returns its loop state; otherwise (a fresh stage) returns nothing.
  template <class S>
  std::optional<nlohmann::json> resume_into(S& sim, TimeSeries& ts) {
    if (resume_.is_null()) return std::nullopt;
    const std::string where = checkpoint_path(out_).string() + ": $.stage_state";
    if (!resume_.is_object() || !resume_.contains("simulation") || !resume_.contains("series") ||
        !resume_.contains("loop") || !resume_.value("wall_seconds", nlohmann::json()).is_number())
      throw io::InputError(where, "must hold simulation, series, loop and wall_seconds");
    io::LoadArchive ar(resume_["simulation"], where + ".simulation");
    sim.visit_state(ar);
    ts = TimeSeries::from_json(resume_["series"], where + ".series");
    wall_before_ = resume_["wall_seconds"].get<double>();
    nlohmann::json loop = std::move(resume_["loop"]);
    resume_ = nullptr;
    last_good_ = st_;
    capture(sim, last_good_);
    last_good_.time = st_.time + sim.time();
    last_good_step_ = sim.steps();
    if (const auto every = p_.snapshot_every_steps)
      next_snapshot_ = (sim.steps() / every + 1) * every;
    return loop;
  }

  // VTK snapshots: snapshots/<stage index>-<stage>-<step>-{discs,contacts}.vtp, listed in
  // time by discs.pvd and contacts.pvd (ParaView opens these).
  template <class S>
  void snapshot(const S& sim, const Stage& stage) {
    char step[32];
    std::snprintf(step, sizeof step, "%010zu", sim.steps());
    const std::string base = std::to_string(index_) + "-" + stage.name + "-" + step;
    const auto dir = out_ / "snapshots";
    std::filesystem::create_directories(dir);
    io::write_atomically(dir / (base + "-discs.vtp"), io::vtk_discs(sim));
    io::write_atomically(dir / (base + "-contacts.vtp"), io::vtk_contacts(sim));
    const double time = st_.time + sim.time();
    if (!snapshots_.empty() && snapshots_.back().file == base)
      snapshots_.back().time = time;
    else
      snapshots_.push_back({time, base});
    for (const char* kind : {"discs", "contacts"}) {
      std::vector<io::Snapshot> files;
      for (const auto& s : snapshots_)
        files.push_back({s.time, "snapshots/" + s.file + "-" + kind + ".vtp"});
      io::write_atomically(out_ / (std::string(kind) + ".pvd"), io::vtk_collection(files));
    }
    if (const auto every = p_.snapshot_every_steps)
      next_snapshot_ = (sim.steps() / every + 1) * every;
  }
  nlohmann::json snapshot_list() const {
    nlohmann::json l = nlohmann::json::array();
    for (const auto& s : snapshots_) l.push_back({s.time, s.file});
    return l;
  }

  // A resumed loop state refused: its `key` (empty: the loop state itself) is `what`.
  [[noreturn]] void bad_loop(const std::string& key, const std::string& what) const {
    throw io::InputError(
        checkpoint_path(out_).string() + ": $.stage_state.loop" + (key.empty() ? "" : "." + key),
        what);
  }
  // A value of a resumed loop state, checked.
  template <class T>
  T loop_value(const nlohmann::json& loop, const char* key) const {
    try {
      return loop.at(key).get<T>();
    } catch (const nlohmann::json::exception&) {
      bad_loop(key, "is missing or has the wrong type");
    }
  }

  template <class Law, class Cell>
  using Sim = Simulation<Law, Step, Cell, Search>;

  Search make_search() const {
    if constexpr (std::is_same_v<Search, search::VerletList>)
      return search::VerletList(
          p_.skin, p_.inner_skin > 0.0 ? p_.inner_skin : search::VerletList::automatic);
    else
      return Search{};
  }
  double dt() const { return time_step(p_, st_); }
  double total_mass() const {
    double m = 0.0;
    for (double r : st_.radius) m += st_.density * pi * r * r;
    return m;
  }
  double mean_diameter() const { return measure::mean_diameter(st_.radius); }
  std::filesystem::path csv_path(const std::string& name) const {
    return out_ / (std::to_string(index_) + "-" + name + ".csv");
  }

  // Calls f(law) with the frictional law if mu > 0, else the frictionless one.
  template <class F>
  void with_law(double mu, double zeta, F&& f) const {
    contact::LinearNormal::Params normal{p_.model.kn(), zeta};
    if (mu > 0.0) {
      contact::LinearFrictional::Params prm{normal, {p_.model.kt_over_kn, mu, p_.model.zeta_t}};
      f(contact::LinearFrictional(prm));
    } else {
      f(contact::LinearFrictionless(contact::LinearFrictionless::Params{normal, {}}));
    }
  }

  template <class Law, class Cell>
  Sim<Law, Cell> build(const Law& law, Cell cell) const {
    Sim<Law, Cell> sim(law, std::move(cell), make_search(), to_particles<Law::produces_torque>(st_),
                       dt());
    sim.set_threads(p_.threads);
    load_springs(sim, st_);
    return sim;
  }

  cell::Controlled controlled(cell::Control c, const CellSettings& s) const {
    c.mass = s.mass > 0.0 ? s.mass * total_mass() / double(st_.size()) : total_mass();
    c.max_strain_rate = s.max_strain_rate;
    cell::Controlled cell(st_.h, c);
    cell.set_h_dot(st_.h_dot);
    return cell;
  }

  // Stops the run (BlowUp; the stage's handler saves the last good state) if the state is no
  // longer sound: non-finite values, an overlap beyond max_overlap, a kinetic energy beyond
  // max_kinetic_energy; otherwise, every `record_every_steps`, remembers the state as good.
  template <class S>
  void guard(const S& sim, const Stage&) {
    auto advice = [&] {
      std::ostringstream a;
      a << "The time step is probably too large for the contact stiffness (dt_factor = "
        << p_.dt_factor << ", kappa = " << p_.model.kappa << "): lower dt_factor";
      return a.str();
    };
    try {
      sim.check_health(p_.max_overlap);
    } catch (const BlowUp& e) {
      throw BlowUp(std::string(e.what()) + ". " + advice() +
                   " (or raise max_overlap if such overlaps are meant)");
    }
    const auto& q = sim.particles();
    const double d = mean_diameter();
    const double scale = p_.model.sigma0 * d * d * double(q.size());
    if (const double ek = measure::kinetic_energy(q) / scale; ek > p_.max_kinetic_energy) {
      std::size_t worst = 0;
      for (std::size_t i = 1; i < q.size(); ++i)
        if (q.mass[i] * q.v[i].squaredNorm() > q.mass[worst] * q.v[worst].squaredNorm()) worst = i;
      std::ostringstream m;
      m << "kinetic-energy runaway at step " << sim.steps() << ": " << ek
        << " sigma0 d^2 per disc, beyond max_kinetic_energy = " << p_.max_kinetic_energy
        << " (the fastest disc: " << worst << ", speed " << q.v[worst].norm()
        << "): energy is being created. " << advice()
        << " (or raise max_kinetic_energy if such agitation is meant)";
      throw BlowUp(m.str());
    }
    if (sim.steps() >= last_good_step_ + p_.record_every_steps || sim.steps() < last_good_step_) {
      last_good_ = st_;
      capture(sim, last_good_);
      last_good_.time = st_.time + sim.time();
      last_good_step_ = sim.steps();
    }
  }

  template <class S>
  Row row(const S& sim, double gamma, double area_ref, double sigma_n) const {
    return sample(sim, sim.steps(), st_.time + sim.time(), gamma, area_ref, sigma_n);
  }

  template <class S>
  nlohmann::json finish(S& sim, TimeSeries& ts, double gamma, double area_ref, double sigma_n,
                        const std::string& name) {
    // (the final state's row, unless the stage's loop has just written it)
    if (ts.rows() == 0 || ts.last().step != sim.steps()) ts.add(row(sim, gamma, area_ref, sigma_n));
    ts.write(csv_path(name));
    if (p_.snapshot_every_steps) snapshot(sim, p_.stages[index_]);
    nlohmann::json e = summary_measures(ts.last());
    e["steps"] = sim.steps();
    e["time"] = sim.time();
    e["time_series"] = csv_path(name).filename().string();
    capture(sim, st_);
    st_.time += sim.time();
    return e;
  }

  // S0: discs on a square lattice, a gas.
  nlohmann::json run_stage(const Stage&, const LatticeStage& l) {
    prep::LatticeSpec spec;
    spec.nx = spec.ny = std::size_t(std::llround(std::sqrt(double(p_.particles.count))));
    spec.d_min = p_.particles.d_min;
    spec.d_max = p_.particles.d_max;
    spec.e0 = l.e0;
    spec.density = p_.particles.density;
    spec.seed = p_.particles.seed;
    const auto sample = prep::square_lattice<false>(spec);
    st_ = State{};
    st_.density = spec.density;
    st_.radius = sample.particles.radius;
    st_.s = sample.particles.s;
    st_.v.assign(st_.size(), Vec2::Zero());
    st_.omega.assign(st_.size(), 0.0);
    st_.h = sample.h;
    return {{"steps", 0},
            {"time", 0.0},
            {"void_ratio", measure::void_ratio(st_.radius, st_.h.determinant())},
            {"contacts", 0},
            {"rattler_fraction", 1.0},
            {"coordination", 0.0},
            {"coordination_all", 0.0},
            {"pressure", 0.0}};
  }

  // S1 / S4: agitation at constant volume until every disc has travelled K diameters.
  nlohmann::json run_stage(const Stage& stage, const ShakeStage& k) {
    nlohmann::json out;
    with_law(k.mu, k.zeta, [&](const auto& law) {
      auto sim = build(law, cell::Fixed(st_.h));
      auto& p = sim.particles();
      const double d = mean_diameter();
      const double target = k.energy * p_.model.sigma0 * d * d * double(p.size());
      std::mt19937_64 rng(k.seed);
      std::vector<double> path(p.size(), 0.0);
      TimeSeries ts;
      io::Progress progress(stage.name);
      const double area = sim.cell().area();
      std::size_t redraws = 1;
      double done = 0.0;
      if (const auto loop = resume_into(sim, ts)) {
        path = loop_value<std::vector<double>>(*loop, "path");
        if (path.size() != p.size() ||
            !std::all_of(path.begin(), path.end(), [](double x) { return x >= 0.0 && x < 1e300; }))
          bad_loop("path", "must hold one finite distance >= 0 per disc");
        std::istringstream rng_state(loop_value<std::string>(*loop, "rng"));
        if (!(rng_state >> rng))
          bad_loop("rng", "is not the state of the shaker's random generator");
        redraws = loop_value<std::size_t>(*loop, "redraws");
        done = loop_value<double>(*loop, "done");
        if (!std::isfinite(done))  // (a NaN would end the stage at once)
          bad_loop("done", "must be finite");
      } else {
        prep::random_velocities(p, target, rng);
        sim.restart();
      }
      while (done < 1.0) {
        if (sim.steps() >= k.max_steps)
          throw std::runtime_error("shake '" + stage.name +
                                   "': not done after max_steps = " + std::to_string(k.max_steps) +
                                   " (raise it or lower 'diameters')");
        for (int n = 0; n < 100; ++n) {
          sim.step();
          for (std::size_t i = 0; i < p.size(); ++i) path[i] += p.v[i].norm() * sim.dt();
        }
        guard(sim, stage);
        done = 1e300;
        for (std::size_t i = 0; i < p.size(); ++i)
          done = std::min(done, path[i] / (k.diameters * 2.0 * p.radius[i]));
        if (measure::kinetic_energy(p) < k.redraw_below * target) {
          prep::random_velocities(p, target, rng);
          sim.restart();
          ++redraws;
        }
        // (a row where these 100 steps passed a multiple of record_every_steps)
        if (sim.steps() / p_.record_every_steps != (sim.steps() - 100) / p_.record_every_steps)
          ts.add(row(sim, 0.0, area, p_.model.sigma0));
        char m[96];
        std::snprintf(m, sizeof m, "min distance %.1f of %g diameters", done * k.diameters,
                      k.diameters);
        progress.update(std::min(done, 1.0), sim.steps(), m);
        safe_point(sim, ts, stage, [&] {
          std::ostringstream r;
          r << rng;
          return nlohmann::json{
              {"path", path}, {"rng", r.str()}, {"redraws", redraws}, {"done", done}};
        });
      }
      progress.finish();
      for (auto& v : p.v) v.setZero();
      if constexpr (std::decay_t<decltype(sim)>::rotating)
        std::fill(p.angular.omega.begin(), p.angular.omega.end(), 0.0);
      else
        std::fill(st_.omega.begin(), st_.omega.end(), 0.0);
      sim.restart();
      out = finish(sim, ts, 0.0, area, p_.model.sigma0, stage.name);
      out["velocity_redraws"] = redraws;
    });
    return out;
  }

  // S2 / S5: isotropic compression to sigma0 until the equilibrium rule holds.
  nlohmann::json run_stage(const Stage& stage, const CompressStage& c) {
    nlohmann::json out;
    with_law(c.mu, c.zeta, [&](const auto& law) {
      auto sim = build(law, controlled(cell::Control::isotropic(c.sigma0, 1.0), c.cell));
      TimeSeries ts;
      io::Progress progress(stage.name);
      const double area = sim.cell().area();
      std::size_t last_row = 0;
      prep::EquilibriumStatus from;
      if (const auto loop = resume_into(sim, ts)) {
        last_row = loop_value<std::size_t>(*loop, "last_row");
        from.steps = loop_value<std::size_t>(*loop, "steps");
        from.passed = loop_value<std::size_t>(*loop, "passed");
        // (saved only before the rule held: fewer than `hold` checks passed)
        if (last_row > from.steps || from.passed >= c.rule.hold)
          bad_loop("", "last_row must be at most steps, and passed below the rule's hold (" +
                           std::to_string(c.rule.hold) + ")");
      }
      // (at every check that has not converged, and between checks further apart than
      // safe_point_steps: a signal is answered within that many steps)
      const auto at_safe_point = [&](std::size_t steps, std::size_t passed) {
        safe_point(sim, ts, stage, [&] {
          return nlohmann::json{{"last_row", last_row}, {"steps", steps}, {"passed", passed}};
        });
      };
      const auto st = prep::run_to_equilibrium(
          sim, c.rule, c.cell.damping_ratio,
          [&](const prep::EquilibriumStatus& s) {
            guard(sim, stage);
            if (s.steps - last_row >= p_.record_every_steps) {
              ts.add(row(sim, 0.0, area, c.sigma0));
              last_row = s.steps;
            }
            char m[160];
            std::snprintf(m, sizeof m, "p/sigma0 %.5f  e %.4f  Ek %.1e  unbalanced %.1e",
                          s.pressure / c.sigma0, s.void_ratio, s.kinetic, s.unbalanced);
            progress.update(-1.0, s.steps, m);
            if (!s.converged) at_safe_point(s.steps, s.passed);
          },
          from,
          [&](std::size_t steps, std::size_t passed) {  // (between two checks)
            guard(sim, stage);
            at_safe_point(steps, passed);
          },
          safe_point_steps);
      progress.finish();
      out = finish(sim, ts, 0.0, area, c.sigma0, stage.name);
      out["converged"] = st.converged;
      out["equilibrium"] = {{"stress_error", st.stress_error},
                            {"unbalanced_force", st.unbalanced},
                            {"kinetic_energy", st.kinetic}};
      if (!st.converged) {
        converged_ = false;
        std::fprintf(stderr,
                     "gdem-run: warning: stage '%s' did not reach equilibrium in %zu steps\n",
                     stage.name.c_str(), st.steps);
      }
    });
    return out;
  }

  // S3: homothetic dilation r' = (1 + alpha) r of cell and positions.
  nlohmann::json run_stage(const Stage&, const DilateStage& d) {
    double alpha = 0.0;
    if (d.alpha) {
      alpha = *d.alpha;
    } else {
      // The smallest alpha that opens every contact: max over overlapping pairs of
      // (R_i + R_j) / |r_ij| - 1, plus the margin.
      const auto sim = build(contact::LinearFrictionless{}, cell::Fixed(st_.h));
      const auto& pr = sim.pairs();
      const auto& s = sim.particles().s;
      double ratio = 1.0;
      for (std::size_t k = 0; k < pr.size(); ++k) {
        const double dist = (st_.h * (s[pr.j[k]] - s[pr.i[k]] + pr.shift[k])).norm();
        ratio = std::max(ratio, (st_.radius[pr.i[k]] + st_.radius[pr.j[k]]) / dist);
      }
      alpha = ratio > 1.0 ? (1.0 + d.margin) * ratio - 1.0 : 0.0;
    }
    st_.h *= 1.0 + alpha;
    st_.h_dot.setZero();
    st_.springs.clear();
    const auto sim = build(contact::LinearFrictionless{}, cell::Fixed(st_.h));
    nlohmann::json e =
        summary_measures(sample(sim, 0, st_.time, 0.0, st_.h.determinant(), p_.model.sigma0));
    e["steps"] = 0;
    e["time"] = 0.0;
    e["alpha"] = alpha;
    return e;
  }

  // Simple shear at constant sigma_n: h_xy driven at gamma_dot h_yy, h_xx fixed, h_yy
  // stress-controlled; gamma_dot from the inertial number.
  nlohmann::json run_stage(const Stage& stage, const ShearStage& h) {
    nlohmann::json out;
    const double gamma_dot =
        measure::shear_rate_for(h.inertial_number, mean_diameter(), st_.density, h.sigma_n);
    with_law(h.mu, h.zeta, [&](const auto& law) {
      auto sim =
          build(law, controlled(cell::Control::simple_shear(gamma_dot, h.sigma_n, 1.0), h.cell));
      TimeSeries ts;
      io::Progress progress(stage.name);
      const double area = sim.cell().area();
      // steps for a strain (at least one; clamped where a tiny rate would overflow the count)
      const auto steps_for = [&](double strain) {
        const double n = std::ceil(strain / (gamma_dot * sim.dt()));
        return n >= 1e18 ? std::size_t(1e18) : std::max<std::size_t>(1, std::size_t(n));
      };
      const std::size_t per_row = steps_for(h.record_every);
      auto gamma = [&] { return sim.cell().accumulated_strain()(0, 1); };
      double peak = -1e300, gamma_peak = 0.0;
      std::size_t row_left = 0;  // (steps left before the next row; 0: a row starts)
      if (const auto loop = resume_into(sim, ts)) {
        peak = loop_value<double>(*loop, "peak");
        gamma_peak = loop_value<double>(*loop, "gamma_at_peak");
        row_left = loop_value<std::size_t>(*loop, "row_left");
        if (row_left > per_row)  // (a row is at most per_row steps)
          bad_loop("row_left", "must be at most a row's " + std::to_string(per_row) +
                                   " steps, got " + std::to_string(row_left));
      } else {
        ts.add(row(sim, 0.0, area, h.sigma_n));
      }
      const auto loop_state = [&] {
        return nlohmann::json{
            {"peak", peak}, {"gamma_at_peak", gamma_peak}, {"row_left", row_left}};
      };
      while (row_left > 0 || gamma() < h.gamma_max) {
        if (row_left == 0) row_left = std::min(per_row, steps_for(h.gamma_max - gamma()));
        // (a safe point after every chunk, not only at rows: a row may be millions of steps)
        while (row_left > 0) {
          const std::size_t chunk = std::min(row_left, safe_point_steps);
          prep::damp_cell(sim, h.cell.damping_ratio);
          sim.run(chunk);
          guard(sim, stage);
          row_left -= chunk;
          if (row_left > 0) safe_point(sim, ts, stage, loop_state);
        }
        const Row r = row(sim, gamma(), area, h.sigma_n);
        ts.add(r);
        if (r.tau_over_sigma_n > peak) {
          peak = r.tau_over_sigma_n;
          gamma_peak = r.gamma;
        }
        char m[128];
        std::snprintf(m, sizeof m, "gamma %.4f  tau/sigma_n %.4f  eps_v %.5f", r.gamma,
                      r.tau_over_sigma_n, r.eps_v);
        progress.update(std::min(1.0, r.gamma / h.gamma_max), sim.steps(), m);
        safe_point(sim, ts, stage, loop_state);
      }
      progress.finish();
      const double g = gamma();
      out = finish(sim, ts, g, area, h.sigma_n, stage.name);
      out["gamma"] = g;
      out["shear_rate"] = gamma_dot;
      out["inertial_number"] = h.inertial_number;
      out["tau_over_sigma_n_max"] = peak;
      out["gamma_at_peak"] = gamma_peak;
      out["friction_angle_deg"] = std::atan(peak) * 180.0 / pi;
      out["eps_v_final"] = ts.last().eps_v;
    });
    return out;
  }

  nlohmann::json run_stage(const Stage&, const SaveStage& s) {
    if (s.format == "lammps")
      write_lammps_data(out_ / s.file, st_);
    else
      write_state(out_ / s.file, st_);
    return {{"steps", 0}, {"time", 0.0}, {"file", s.file}, {"format", s.format}};
  }

  const Protocol& p_;
  std::filesystem::path out_;
  nlohmann::json source_;
  nlohmann::json resume_;  ///< the checkpoint's stage_state until the stage resumes from it
  std::chrono::steady_clock::time_point t0_, last_checkpoint_ = std::chrono::steady_clock::now();
  double wall_before_ = 0.0;  ///< wall seconds the stage ran before the checkpoint resumed
  std::size_t next_snapshot_ = 0;
  std::vector<io::Snapshot> snapshots_;  ///< times and base names of the VTK snapshots
  State st_;
  nlohmann::json summary_;
  std::size_t index_ = 0;
  State last_good_;
  std::size_t last_good_step_ = 0;
  bool converged_ = true;
};

/// Runs `p` with the integrator and neighbour search it names. With `source` (see Runner)
/// the run writes checkpoints; with `checkpoint` (read_checkpoint) it continues that one.
inline nlohmann::json run_protocol(const Protocol& p, State initial,
                                   const std::filesystem::path& out, bool& converged,
                                   const nlohmann::json& source = nullptr,
                                   const nlohmann::json* checkpoint = nullptr) {
  auto go = [&](auto step, auto search) {
    Runner<decltype(step), decltype(search)> r(p, out, source);
    auto s = checkpoint ? r.resume(*checkpoint) : r.run(std::move(initial));
    converged = r.converged();
    return s;
  };
  auto with_search = [&](auto step) {
    if (p.search == SearchKind::verlet) return go(step, search::VerletList(1.0));
    return go(step, search::CellList{});
  };
  switch (p.integrator) {
    case Integrator::gear3:
      return with_search(integrate::Gear3{});
    case Integrator::velocity_verlet:
      return with_search(integrate::VelocityVerlet{});
    default:
      return with_search(integrate::SymplecticEuler{});
  }
}

}  // namespace gdem::protocol
