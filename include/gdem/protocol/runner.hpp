// Runs a protocol stage by stage, switching compiled configuration where a stage needs it
// and carrying the state over, and writes summary.json, one CSV per stage and the state.
#pragma once

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

#include "gdem/catalogue.hpp"
#include "gdem/io/atomic_file.hpp"
#include "gdem/io/progress.hpp"
#include "gdem/measure/inertial_number.hpp"
#include "gdem/prep/agitate.hpp"
#include "gdem/prep/cell_damping.hpp"
#include "gdem/prep/equilibrium.hpp"
#include "gdem/prep/lattice.hpp"
#include "gdem/protocol/protocol.hpp"
#include "gdem/protocol/state.hpp"
#include "gdem/protocol/state_file.hpp"
#include "gdem/protocol/time_series.hpp"

namespace gdem::protocol {

/// The first state of a protocol: the saved state it names, or none (a lattice stage makes it).
inline State initial_state(const Protocol& p) {
  if (p.particles.from) return read_state(*p.particles.from);
  return {};
}

/// Runs the stages of `p` from `state`, writing into `out` (which must exist).
/// Stage by stage: lattice (S0), shake (S1, S4: fixed cell), compress (S2, S5: isotropic,
/// stress-controlled cell), dilate (S3), shear (simple shear at constant sigma_n), save.
/// Each stage with mu = 0 runs the frictionless configuration (no springs, no spins are
/// integrated: the spins are kept unchanged in the state), mu > 0 the frictional one.
template <class Step, class Search>
class Runner {
 public:
  Runner(const Protocol& p, std::filesystem::path out) : p_(p), out_(std::move(out)) {}

  /// Runs every stage; returns the summary (also written to out/summary.json). Throws on
  /// errors. `converged()` tells whether every compression reached its equilibrium rule.
  nlohmann::json run(State state) {
    st_ = std::move(state);
    summary_ = {{"gdem", "0.1.0"}, {"stages", nlohmann::json::array()}};
    for (std::size_t k = 0; k < p_.stages.size(); ++k) {
      const auto& stage = p_.stages[k];
      index_ = k;
      last_good_ = st_;
      last_good_step_ = 0;
      const auto t0 = std::chrono::steady_clock::now();
      nlohmann::json entry;
      try {
        entry = std::visit([&](const auto& spec) { return run_stage(stage, spec); }, stage.spec);
      } catch (const std::invalid_argument& e) {
        // A state the configuration refuses (a cell grown too small for its discs, ...).
        write_state(out_ / "last_good_state.json", last_good_);
        throw std::runtime_error("stage '" + stage.name + "': " + e.what() +
                                 ". The last good state is in last_good_state.json");
      }
      const double wall =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      const double steps = entry.value("steps", 0.0);
      entry["name"] = stage.name;
      entry["type"] = stage.type;
      entry["wall_seconds"] = wall;
      entry["particle_steps_per_second"] = wall > 0.0 ? steps * double(st_.size()) / wall : 0.0;
      summary_["stages"].push_back(entry);
      io::write_atomically(out_ / "summary.json", summary_.dump(2) + "\n");
    }
    write_state(out_ / "state.json", st_);
    summary_["final_state"] = "state.json";
    summary_["converged"] = converged_;
    io::write_atomically(out_ / "summary.json", summary_.dump(2) + "\n");
    return summary_;
  }

  bool converged() const { return converged_; }

 private:
  template <class Law, class Cell>
  using Sim = Simulation<Law, Step, Cell, Search>;

  Search make_search() const {
    if constexpr (std::is_same_v<Search, search::VerletList>)
      return search::VerletList(p_.skin);
    else
      return Search{};
  }
  double dt() const {
    const double r_min = *std::min_element(st_.radius.begin(), st_.radius.end());
    return p_.dt_factor * std::sqrt(st_.density * pi * r_min * r_min / p_.model.kn());
  }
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

  // Stops the run if the state is no longer sound, after saving the last state that was;
  // otherwise, every `record_every_steps`, remembers the current state as good.
  template <class S>
  void guard(const S& sim, const Stage& stage) {
    try {
      sim.check_health(p_.max_overlap);
    } catch (const BlowUp& e) {
      write_state(out_ / "last_good_state.json", last_good_);
      std::ostringstream m;
      m << "stage '" << stage.name << "': " << e.what() << ". The time step is probably too large"
        << " for the contact stiffness (dt_factor = " << p_.dt_factor
        << ", kappa = " << p_.model.kappa
        << "): lower dt_factor (or raise max_overlap if such overlaps are meant). The last good "
        << "state (time " << last_good_.time << ") is in last_good_state.json";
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
    ts.add(row(sim, gamma, area_ref, sigma_n));
    ts.write(csv_path(name));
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
      prep::random_velocities(p, target, rng);
      sim.restart();
      std::vector<double> path(p.size(), 0.0);
      TimeSeries ts;
      io::Progress progress(stage.name);
      const double area = sim.cell().area();
      std::size_t redraws = 1;
      double done = 0.0;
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
        if (sim.steps() % p_.record_every_steps < 100) ts.add(row(sim, 0.0, area, p_.model.sigma0));
        char m[96];
        std::snprintf(m, sizeof m, "min distance %.1f of %g diameters", done * k.diameters,
                      k.diameters);
        progress.update(std::min(done, 1.0), sim.steps(), m);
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
      const auto st = prep::run_to_equilibrium(
          sim, c.rule, c.cell.damping_ratio, [&](const prep::EquilibriumStatus& s) {
            guard(sim, stage);
            if (s.steps - last_row >= p_.record_every_steps) {
              ts.add(row(sim, 0.0, area, c.sigma0));
              last_row = s.steps;
            }
            char m[160];
            std::snprintf(m, sizeof m, "p/sigma0 %.5f  e %.4f  Ek %.1e  unbalanced %.1e",
                          s.pressure / c.sigma0, s.void_ratio, s.kinetic, s.unbalanced);
            progress.update(-1.0, s.steps, m);
          });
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
      const auto per_row =
          std::max<std::size_t>(1, std::size_t(std::ceil(h.record_every / (gamma_dot * sim.dt()))));
      auto gamma = [&] { return sim.cell().accumulated_strain()(0, 1); };
      double peak = -1e300, gamma_peak = 0.0;
      ts.add(row(sim, 0.0, area, h.sigma_n));
      while (gamma() < h.gamma_max) {
        const auto left = std::size_t(std::ceil((h.gamma_max - gamma()) / (gamma_dot * sim.dt())));
        for (std::size_t n = std::min(per_row, std::max<std::size_t>(left, 1)); n > 0;) {
          const std::size_t chunk = std::min<std::size_t>(n, 500);
          prep::damp_cell(sim, h.cell.damping_ratio);
          sim.run(chunk);
          guard(sim, stage);
          n -= chunk;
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
    write_state(out_ / s.file, st_);
    return {{"steps", 0}, {"time", 0.0}, {"file", s.file}};
  }

  const Protocol& p_;
  std::filesystem::path out_;
  State st_;
  nlohmann::json summary_;
  std::size_t index_ = 0;
  State last_good_;
  std::size_t last_good_step_ = 0;
  bool converged_ = true;
};

/// Runs `p` with the integrator and neighbour search it names.
inline nlohmann::json run_protocol(const Protocol& p, State initial,
                                   const std::filesystem::path& out, bool& converged) {
  auto go = [&](auto step, auto search) {
    Runner<decltype(step), decltype(search)> r(p, out);
    auto s = r.run(std::move(initial));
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
