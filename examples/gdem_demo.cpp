// gdem-demo: prepares a disc packing by isotropic compression and prints its measures.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <string_view>

#include "gdem/catalogue.hpp"
#include "gdem/io/progress.hpp"
#include "gdem/measure/coordination.hpp"
#include "gdem/measure/stress.hpp"
#include "gdem/measure/void_ratio.hpp"
#include "gdem/prep/agitate.hpp"
#include "gdem/prep/equilibrium.hpp"
#include "gdem/prep/lattice.hpp"

namespace {

struct Options {
  std::size_t side = 32;  // N = side^2
  double mu = 0.0;
  double kappa = 1e4;
  double zeta = 0.7;
  double dt_factor = 0.02;
  double cell_damping = 0.2;
  std::uint64_t seed = 1;
};

[[noreturn]] void usage(const char* msg) {
  std::fprintf(stderr,
               "%s\nusage: gdem-demo [--side N] [--mu MU] [--kappa K] [--zeta Z] [--dt-factor F] "
               "[--seed S] [--cell-damping ZC]\n  (ZC: cell damping as a fraction of the critical "
               "damping of the cell mode, default 0.2)\n  prepares side^2 discs by isotropic "
               "compression to sigma0 = 1 and "
               "prints e, contacts, Z, Z*, pressure\n",
               msg);
  std::exit(2);
}

Options parse(int argc, char** argv) {
  Options o;
  for (int k = 1; k < argc; ++k) {
    const std::string_view a = argv[k];
    if (a == "--help" || a == "-h") usage("gdem-demo");
    if (k + 1 >= argc) usage(("missing value after " + std::string(a)).c_str());
    const char* v = argv[++k];
    char* end = nullptr;
    const double x = std::strtod(v, &end);
    if (end == v || *end != '\0' || !std::isfinite(x))
      usage(("not a finite number: " + std::string(a) + " " + v).c_str());
    const bool whole = x == std::floor(x);
    if (a == "--side" && x >= 4 && x <= 10000 && whole)
      o.side = std::size_t(x);
    else if (a == "--mu" && x >= 0)
      o.mu = x;
    else if (a == "--kappa" && x > 0)
      o.kappa = x;
    else if (a == "--zeta" && x >= 0 && x < 1)
      o.zeta = x;
    else if (a == "--dt-factor" && x > 0)
      o.dt_factor = x;
    else if (a == "--seed" && x >= 0 && x <= 9007199254740992.0 && whole)
      o.seed = std::uint64_t(x);
    else if (a == "--cell-damping" && x >= 0)
      o.cell_damping = x;
    else
      usage(("unknown option or bad value: " + std::string(a) + " " + v).c_str());
  }
  // (the refusal bound of the protocol runner: past it a dense packing's stiffest modes grow)
  if (const double bound = gdem::integrate::max_dt_factor<gdem::integrate::Gear3>(o.zeta);
      o.dt_factor > bound)
    usage(("--dt-factor " + std::to_string(o.dt_factor) + " is past Gear's stability bound " +
           std::to_string(bound) + " at --zeta " + std::to_string(o.zeta))
              .c_str());
  return o;
}

template <class Sim>
int run(const Options& o) {
  using namespace gdem;
  constexpr double sigma0 = 1.0;
  prep::LatticeSpec spec;
  spec.nx = spec.ny = o.side;
  spec.seed = o.seed;
  auto sample = prep::square_lattice<Sim::rotating>(spec);
  auto& p = sample.particles;
  std::mt19937_64 rng(o.seed + 1);
  prep::random_velocities(p, 0.5 * double(p.size()) * sigma0 * 0.1, rng);

  typename Sim::LawType::Params law;
  law.normal.kn = o.kappa * sigma0;
  law.normal.zeta = o.zeta;
  if constexpr (Sim::rotating) law.tangential.mu = o.mu;
  double m_min = p.mass[0];
  for (double m : p.mass) m_min = std::min(m_min, m);
  const double dt = o.dt_factor * std::sqrt(m_min / law.normal.kn);
  auto control = cell::Control::isotropic(sigma0, cell::Controlled::default_mass(p));
  const double skin = 0.1 * spec.d_min;
  Sim sim(typename Sim::LawType(law), cell::Controlled(sample.h, control), search::VerletList(skin),
          std::move(p), dt);

  std::fprintf(stderr, "gdem-demo: %zu discs, mu = %g, kappa = %g, dt = %.3g\n",
               sim.particles().size(), o.mu, o.kappa, dt);
  const auto t0 = std::chrono::steady_clock::now();
  prep::EquilibriumRule rule;
  io::Progress progress("compress");
  const auto st =
      prep::run_to_equilibrium(sim, rule, o.cell_damping, [&](const prep::EquilibriumStatus& s) {
        char m[160];
        std::snprintf(m, sizeof m, "p/sigma0 = %.5f  e = %.4f  Ek = %.1e  unbalanced = %.1e",
                      s.pressure / sigma0, s.void_ratio, s.kinetic, s.unbalanced);
        progress.update(-1.0, s.steps, m);
      });
  progress.finish();
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const auto c = measure::coordination(sim);
  const Mat2 sigma = sim.stress();
  std::printf("equilibrium      %s after %zu steps (%.1f s, %.3g particle-steps/s)\n",
              st.converged ? "reached" : "NOT reached", st.steps, wall,
              double(st.steps) * double(sim.particles().size()) / wall);
  std::printf("void ratio e     %.4f\n",
              measure::void_ratio(sim.particles().radius, sim.cell().area()));
  std::printf("contacts N_C     %zu\n", c.contacts);
  std::printf("Z                %.3f\n", c.z);
  std::printf("Z*               %.3f\n", c.z_star);
  std::printf("rattlers x0      %.3f\n", c.rattler_fraction);
  std::printf("pressure p       %.5f (sigma_xx %.5f, sigma_yy %.5f, sigma_xy %.2e)\n",
              measure::pressure(sigma), sigma(0, 0), sigma(1, 1), sigma(0, 1));
  return st.converged ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  const Options o = parse(argc, argv);
  try {
    if (o.mu > 0.0) return run<gdem::catalogue::FrictionalControlled>(o);
    return run<gdem::catalogue::FrictionlessControlled>(o);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "gdem-demo: error: %s\n", e.what());
    return 1;
  }
}
