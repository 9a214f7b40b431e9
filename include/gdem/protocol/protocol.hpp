// A protocol: the particles, the model, the numerics and the ordered stages of one run,
// read strictly from JSON (docs/protocol.md is the schema).
#pragma once

#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <variant>
#include <vector>

#include <nlohmann/json.hpp>

#include "gdem/core/parallel.hpp"
#include "gdem/core/types.hpp"
#include "gdem/integrate/gear3.hpp"
#include "gdem/integrate/symplectic_euler.hpp"
#include "gdem/integrate/velocity_verlet.hpp"
#include "gdem/io/json_reader.hpp"
#include "gdem/prep/equilibrium.hpp"

namespace gdem::protocol {

struct ParticlesSpec {
  std::optional<std::filesystem::path> from;  ///< start from a saved state instead of a lattice
  std::string after;      ///< or from the final state of the sibling run `after` (OUT/../after)
  std::size_t count = 0;  ///< N, a perfect square (square lattice)
  double d_min = 0.25, d_max = 0.5;  ///< diameters uniform in [d_min, d_max]
  double density = 1.0;
  std::uint64_t seed = 1;
};

struct Model {
  double kappa = 1e4;  ///< kN / sigma0
  double sigma0 = 1.0;
  double kt_over_kn = 1.0;
  double zeta = 0.7;    ///< normal damping ratio
  double zeta_t = 0.0;  ///< tangential damping ratio
  double mu = 0.0;      ///< default friction coefficient of the stages
  double kn() const { return kappa * sigma0; }
};

enum class Integrator { gear3, velocity_verlet, symplectic_euler };
enum class SearchKind { verlet, cell };

/// Cell settings of the stress-controlled stages.
struct CellSettings {
  double mass = 0.0;           ///< cell mass M in mean disc masses (0: the total disc mass)
  double damping_ratio = 0.2;  ///< cell damping, a fraction of the critical damping of the
                               ///< cell mode estimated from the affine stiffness (prep::damp_cell)
  double max_strain_rate = 0.0;  ///< cap on |hdot| / |h| (0: none)
};

struct LatticeStage {
  double e0 = 1.0;
};
struct ShakeStage {
  double diameters = 100.0;   ///< stop when every disc has travelled K of its diameters
  double energy = 0.1;        ///< target kinetic energy per disc / (sigma0 d^2)
  double redraw_below = 0.5;  ///< redraw velocities when E_k falls below this x target
  double zeta = 0.1;          ///< contact damping while shaking (weakly dissipative)
  double mu = 0.0;            ///< friction while shaking (frictionless in the study)
  std::uint64_t seed = 1;
  std::size_t max_steps = 100'000'000;
};
struct CompressStage {
  double sigma0 = 1.0;
  double mu = 0.0;
  double zeta = 0.7;
  CellSettings cell;
  prep::EquilibriumRule rule;
};
struct DilateStage {
  std::optional<double> alpha;  ///< absent: the smallest alpha that opens every contact
  double margin = 1e-9;         ///< relative margin added to the automatic alpha
};
struct ShearStage {
  /// A light cell: the drag of its damping, which biases sigma_yy while the sample dilates,
  /// grows with sqrt(M); ten disc masses keep it below 1 % at I = 1e-3 at any N.
  ShearStage() { cell.mass = 10.0; }
  double inertial_number = 5e-4;
  double gamma_max = 0.4;
  double sigma_n = 1.0;
  double mu = 0.0;
  double zeta = 0.7;
  CellSettings cell;
  double record_every = 1e-3;  ///< strain between two rows of the time series
};
struct SaveStage {
  /// the file in the run's directory (not one of its own outputs: state.json is the final
  /// state's, which every run writes anyway)
  std::string file = "saved.json";
  std::string format = "gdem";  ///< "gdem" (JSON state) or "lammps" (data file, "state.data")
};

struct Stage {
  std::string name;  ///< as given, or the stage type
  std::string type;
  std::variant<LatticeStage, ShakeStage, CompressStage, DilateStage, ShearStage, SaveStage> spec;
};

struct Protocol {
  ParticlesSpec particles;
  Model model;
  Integrator integrator = Integrator::gear3;
  SearchKind search = SearchKind::verlet;
  double skin = 0.025;                    ///< Verlet-list skin (length)
  double inner_skin = 0.0;                ///< its inner list's skin; 0: automatic
  double dt_factor = 0.02;                ///< dt = dt_factor sqrt(m_min / kN)
  std::size_t record_every_steps = 2000;  ///< time-series row interval outside shear
  double max_overlap = 0.1;          ///< a deeper overlap (of the smaller radius) stops the run
  double max_kinetic_energy = 10.0;  ///< E_k / (N sigma0 d^2) beyond which the run stops
  bool allow_unstable_dt = false;    ///< run past the estimated stability limit (a warning only)
  double checkpoint_every_seconds = 600.0;  ///< wall time between checkpoints (0: at every chance)
  int threads = 1;  ///< OpenMP threads per simulation (Simulation::set_threads)
  std::size_t snapshot_every_steps = 0;  ///< VTK snapshot interval (0: none)
  std::vector<Stage> stages;
};

namespace detail {

/// A name that is safe as a file name in the output directory.
inline bool plain_name(const std::string& s) {
  // (at most 128 characters: a file name made of it, with a stage's index and a temporary
  // suffix, stays within the 255 a file system allows)
  if (s.empty() || s[0] == '.' || s.size() > 128) return false;
  for (char c : s)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' || c == '-'))
      return false;
  return true;
}

inline CellSettings cell_settings(io::JsonObject& s, CellSettings c) {
  if (!s.has("cell")) return c;
  auto o = s.object("cell");
  c.mass = o.number("mass", c.mass, 0.0, HUGE_VAL);
  c.damping_ratio = o.number("damping_ratio", c.damping_ratio, 0.0, 100.0);
  c.max_strain_rate = o.number("max_strain_rate", c.max_strain_rate, 0.0, HUGE_VAL);
  o.finish();
  return c;
}

inline prep::EquilibriumRule rule(io::JsonObject& s) {
  prep::EquilibriumRule r;
  if (!s.has("equilibrium")) return r;
  auto o = s.object("equilibrium");
  r.stress_tolerance = o.number("stress_tolerance", r.stress_tolerance, 0.0, 1.0, true);
  r.unbalanced_force = o.number("unbalanced_force", r.unbalanced_force, 0.0, 1.0, true);
  r.kinetic_energy = o.number("kinetic_energy", r.kinetic_energy, 0.0, 1.0, true);
  r.check_every = std::size_t(o.integer("check_every", (long long)r.check_every, 1, 1'000'000));
  r.hold = std::size_t(o.integer("hold", (long long)r.hold, 1, 1'000'000));
  r.max_steps = std::size_t(o.integer("max_steps", (long long)r.max_steps, 1, 1'000'000'000'000LL));
  o.finish();
  return r;
}

inline Stage stage(const nlohmann::json& j, const std::string& path, const Protocol& p,
                   std::size_t index) {
  io::JsonObject s(j, path);
  Stage st;
  st.type = s.string_required("type", {"lattice", "shake", "compress", "dilate", "shear", "save"});
  st.name = s.string("name", st.type);
  if (!plain_name(st.name))
    io::JsonObject::fail(
        s.path_of("name"),
        "must be letters, digits, '.', '_' or '-' (at most 128), not starting with '.', got \"" +
            st.name + "\"");
  const double mu_default = p.model.mu;
  if (st.type == "lattice") {
    LatticeStage l;
    l.e0 = s.number("e0", l.e0, 0.0, 100.0, true);
    st.spec = l;
  } else if (st.type == "shake") {
    ShakeStage k;
    k.diameters = s.number("diameters", k.diameters, 0.0, 1e6, true);
    k.energy = s.number("energy", k.energy, 0.0, 1e3, true);
    if (!(k.energy < p.max_kinetic_energy))  // (the runaway guard would stop the shaking)
      io::JsonObject::fail(s.path_of("energy"), "must be below max_kinetic_energy (" +
                                                    io::JsonObject::num(p.max_kinetic_energy) +
                                                    "), which stops a run as a runaway; got " +
                                                    io::JsonObject::num(k.energy));
    k.redraw_below = s.number("redraw_below", k.redraw_below, 0.0, 1.0);
    k.zeta = s.number("zeta", k.zeta, 0.0, 1.0);
    k.mu = s.number("mu", k.mu, 0.0, 1e3);
    k.seed = std::uint64_t(s.integer("seed", (long long)(p.particles.seed + 1000 * index), 0,
                                     std::numeric_limits<long long>::max()));
    k.max_steps =
        std::size_t(s.integer("max_steps", (long long)k.max_steps, 1, 1'000'000'000'000LL));
    st.spec = k;
  } else if (st.type == "compress") {
    CompressStage c;
    c.sigma0 = s.number("sigma0", p.model.sigma0, 0.0, HUGE_VAL, true);
    c.mu = s.number("mu", mu_default, 0.0, 1e3);
    c.zeta = s.number("zeta", p.model.zeta, 0.0, 1.0);
    c.cell = cell_settings(s, c.cell);
    c.rule = rule(s);
    st.spec = c;
  } else if (st.type == "dilate") {
    DilateStage d;
    if (s.has("alpha")) {
      if (s.get("alpha").is_string()) {
        if (s.string_required("alpha", {"auto"}) != "auto") {
        }
      } else {
        d.alpha = s.number_required("alpha", 0.0, 10.0);
      }
    }
    d.margin = s.number("margin", d.margin, 0.0, 0.1);
    st.spec = d;
  } else if (st.type == "shear") {
    ShearStage h;
    h.inertial_number = s.number("inertial_number", h.inertial_number, 0.0, 1.0, true);
    h.gamma_max = s.number("gamma_max", h.gamma_max, 0.0, 100.0, true);
    h.sigma_n = s.number("sigma_n", p.model.sigma0, 0.0, HUGE_VAL, true);
    h.mu = s.number("mu", mu_default, 0.0, 1e3);
    h.zeta = s.number("zeta", p.model.zeta, 0.0, 1.0);
    h.cell = cell_settings(s, h.cell);
    h.record_every = s.number("record_every", h.record_every, 0.0, 100.0, true);
    st.spec = h;
  } else {
    SaveStage v;
    v.format = s.string("format", v.format, {"gdem", "lammps"});
    if (v.format == "lammps") v.file = "state.data";
    v.file = s.string("file", v.file);
    const bool reserved = v.file == "summary.json" || v.file == "state.json" ||
                          v.file == "last_good_state.json" || v.file == "log.txt" ||
                          v.file == "checkpoint.json" || v.file == "snapshots" ||
                          v.file == "discs.pvd" || v.file == "contacts.pvd" ||
                          (v.file.size() > 4 && v.file.substr(v.file.size() - 4) == ".csv");
    if (!plain_name(v.file) || reserved)
      io::JsonObject::fail(
          s.path_of("file"),
          "must be a plain file name (letters, digits, '.', '_', '-'; at most 128) other than "
          "the run's own outputs, got \"" +
              v.file + "\"");
    st.spec = v;
  }
  s.finish();
  return st;
}

}  // namespace detail

/// The largest stable dt factor of the protocol's integrator for contacts of damping ratio
/// zeta in a dense packing (integrate::max_dt_factor).
inline double max_dt_factor(Integrator i, double zeta) {
  switch (i) {
    case Integrator::gear3:
      return integrate::max_dt_factor<integrate::Gear3>(zeta);
    case Integrator::velocity_verlet:
      return integrate::max_dt_factor<integrate::VelocityVerlet>(zeta);
    default:
      return integrate::max_dt_factor<integrate::SymplecticEuler>(zeta);
  }
}

/// Refuses a dt_factor past the stability limit of any stage (its contact damping sets the
/// limit), or only warns with "allow_unstable_dt": true.
inline void check_time_step(const Protocol& p) {
  double limit = 1e300, zeta_at = 0.0;
  for (const auto& st : p.stages) {
    double zeta = -1.0;
    if (const auto* k = std::get_if<ShakeStage>(&st.spec)) zeta = k->zeta;
    if (const auto* c = std::get_if<CompressStage>(&st.spec)) zeta = c->zeta;
    if (const auto* h = std::get_if<ShearStage>(&st.spec)) zeta = h->zeta;
    if (zeta >= 0.0 && max_dt_factor(p.integrator, zeta) < limit) {
      limit = max_dt_factor(p.integrator, zeta);
      zeta_at = zeta;
    }
  }
  if (p.dt_factor <= limit) return;
  std::ostringstream m;
  const char* names[] = {"gear3", "velocity_verlet", "symplectic_euler"};
  m << p.dt_factor << " is past the stability limit of " << names[int(p.integrator)]
    << " for contacts with zeta = " << zeta_at << ": about " << limit
    << " in a dense packing (measured critical time step, "
    << "integrate/stability.hpp); use at most " << 0.5 * limit << " (the study uses 0.02)";
  if (!p.allow_unstable_dt)
    io::JsonObject::fail("$.dt_factor",
                         m.str() + ", or set \"allow_unstable_dt\": true to run anyway");
  std::fprintf(stderr, "gdem: warning: $.dt_factor: %s; running anyway (\"allow_unstable_dt\")\n",
               m.str().c_str());
}

/// Reads a protocol document; relative paths in it are taken from `base_dir`, and a run
/// named in `particles.after` is looked for beside `out_dir` (its final state.json).
inline Protocol parse_protocol(const nlohmann::json& j, const std::filesystem::path& base_dir,
                               const std::filesystem::path& out_dir = {}) {
  io::JsonObject root(j, "$");
  Protocol p;

  auto parts = root.object("particles");
  if (parts.has("from") && parts.has("after"))
    io::JsonObject::fail(parts.path_of("after"), "give either \"from\" or \"after\", not both");
  if (parts.has("from")) {
    p.particles.from = base_dir / parts.string_required("from");
  } else if (parts.has("after")) {
    p.particles.after = parts.string_required("after");
    if (!detail::plain_name(p.particles.after))
      io::JsonObject::fail(parts.path_of("after"),
                           "must name a sibling run (letters, digits, '.', '_' or '-', not "
                           "starting with '.'), got \"" +
                               p.particles.after + "\"");
    p.particles.from = out_dir.parent_path() / p.particles.after / "state.json";
  } else {
    const auto n = parts.integer("count", 0, 1, 100'000'000);
    if (!parts.has("count"))
      io::JsonObject::fail(parts.path_of("count"), "is required (or give \"from\")");
    const auto side = (long long)std::llround(std::sqrt(double(n)));
    if (side * side != n)
      io::JsonObject::fail(parts.path_of("count"),
                           "must be a perfect square (square lattice), got " + std::to_string(n));
    p.particles.count = std::size_t(n);
    p.particles.d_min = parts.number("diameter_min", p.particles.d_min, 0.0, HUGE_VAL, true);
    p.particles.d_max = parts.number("diameter_max", p.particles.d_max, 0.0, HUGE_VAL, true);
    if (p.particles.d_max < p.particles.d_min)
      io::JsonObject::fail(parts.path_of("diameter_max"),
                           "must be >= diameter_min (" + io::JsonObject::num(p.particles.d_min) +
                               "), got " + io::JsonObject::num(p.particles.d_max));
    p.particles.density = parts.number("density", p.particles.density, 0.0, HUGE_VAL, true);
    p.particles.seed =
        std::uint64_t(parts.integer("seed", 1, 0, std::numeric_limits<long long>::max()));
  }
  parts.finish();

  if (root.has("model")) {
    auto m = root.object("model");
    p.model.kappa = m.number("kappa", p.model.kappa, 0.0, HUGE_VAL, true);
    p.model.sigma0 = m.number("sigma0", p.model.sigma0, 0.0, HUGE_VAL, true);
    p.model.kt_over_kn = m.number("kt_over_kn", p.model.kt_over_kn, 0.0, HUGE_VAL, true);
    p.model.zeta = m.number("zeta", p.model.zeta, 0.0, 1.0);
    p.model.zeta_t = m.number("zeta_t", p.model.zeta_t, 0.0, 1.0);
    p.model.mu = m.number("mu", p.model.mu, 0.0, 1e3);
    if (!std::isnormal(p.model.kn()))  // (each factor in range, their product not)
      io::JsonObject::fail(m.path_of("kappa"), "kappa * sigma0 (the normal stiffness kN) is " +
                                                   io::JsonObject::num(p.model.kn()) +
                                                   ", not a usable number");
    m.finish();
  }
  const auto integ =
      root.string("integrator", "gear3", {"gear3", "velocity_verlet", "symplectic_euler"});
  p.integrator = integ == "gear3"             ? Integrator::gear3
                 : integ == "velocity_verlet" ? Integrator::velocity_verlet
                                              : Integrator::symplectic_euler;
  if (root.has("neighbour_search")) {
    auto ns = root.object("neighbour_search");
    p.search = ns.string("type", "verlet", {"verlet", "cell"}) == "verlet" ? SearchKind::verlet
                                                                           : SearchKind::cell;
    if (p.search == SearchKind::verlet) {
      p.skin = ns.number("skin", p.skin, 0.0, HUGE_VAL, true);
      p.inner_skin = ns.number("inner_skin", p.inner_skin, 0.0, p.skin, true);
    } else {
      for (const char* key : {"skin", "inner_skin"})
        if (ns.has(key))
          io::JsonObject::fail(ns.path_of(key), "a cell search, rebuilt every step, has no skin");
      p.skin = 0.0;  // (nor does the minimum image's test count one)
    }
    ns.finish();
  }
  p.dt_factor = root.number("dt_factor", p.dt_factor, 0.0, 1.0, true);
  p.max_overlap = root.number("max_overlap", p.max_overlap, 0.0, 1.0, true);
  p.max_kinetic_energy =
      root.number("max_kinetic_energy", p.max_kinetic_energy, 0.0, HUGE_VAL, true);
  p.allow_unstable_dt = root.boolean("allow_unstable_dt", p.allow_unstable_dt);
  p.checkpoint_every_seconds =
      root.number("checkpoint_every_seconds", p.checkpoint_every_seconds, 0.0, HUGE_VAL);
  p.snapshot_every_steps = std::size_t(
      root.integer("snapshot_every_steps", (long long)p.snapshot_every_steps, 0, 1'000'000'000));
  p.record_every_steps = std::size_t(
      root.integer("record_every_steps", (long long)p.record_every_steps, 1, 1'000'000'000));
  p.threads = int(root.integer("threads", p.threads, 1, 1024));
  if (p.threads > 1 && !parallel::available)
    io::JsonObject::fail(
        "$.threads",
        "this gdem-run was built without OpenMP: only 1 thread, got " + std::to_string(p.threads));

  const auto& stages = root.array("stages");
  if (stages.empty()) io::JsonObject::fail("$.stages", "no stages");
  for (std::size_t k = 0; k < stages.size(); ++k)
    p.stages.push_back(detail::stage(stages[k], "$.stages[" + std::to_string(k) + "]", p, k));
  root.finish();

  // Stages that contradict each other or the particle source.
  for (std::size_t k = 0; k < p.stages.size(); ++k) {
    const auto& st = p.stages[k];
    const std::string path = "$.stages[" + std::to_string(k) + "]";
    if (st.type == "lattice" && k != 0)
      io::JsonObject::fail(path + ".type", "a lattice (S0) can only be the first stage");
    if (st.type == "lattice" && p.particles.from)
      io::JsonObject::fail(path + ".type",
                           "the particles come from a state file: no lattice stage");
  }
  check_time_step(p);
  if (!p.particles.from) {
    // The densest state the stages can reach (e ~ 0.1) must still leave the minimum image
    // exact: the largest interaction range below half the cell side.
    const double d0 = p.particles.d_min, d1 = p.particles.d_max;
    const double disc_area = pi * (d0 * d0 + d0 * d1 + d1 * d1) / 12.0;
    const double side = std::sqrt(1.1 * double(p.particles.count) * disc_area);
    if (!(d1 + p.skin < 0.5 * side)) {
      // (named: the skin where the discs alone would fit, else the count; more discs always do)
      const bool skin = d1 < 0.5 * side;
      io::JsonObject::fail(skin ? "$.neighbour_search.skin" : "$.particles.count",
                           std::to_string(p.particles.count) +
                               " discs make a periodic cell too small for "
                               "discs of diameter up to " +
                               io::JsonObject::num(d1) + " and a skin of " +
                               io::JsonObject::num(p.skin) + " once dense (side about " +
                               io::JsonObject::num(side) +
                               ", which must exceed twice their sum); " +
                               (skin ? "use a smaller skin or more discs" : "use more discs"));
    }
  }
  if (!p.particles.from && p.stages.front().type != "lattice")
    io::JsonObject::fail("$.stages[0].type",
                         "without \"particles.from\" the first stage must be a lattice, got \"" +
                             p.stages.front().type + "\"");
  return p;
}

inline Protocol read_protocol(const std::filesystem::path& path,
                              const std::filesystem::path& out_dir = {}) {
  const auto j = io::read_json_file(path.string(), "protocol file");
  return parse_protocol(j, path.parent_path(), out_dir);
}

}  // namespace gdem::protocol
