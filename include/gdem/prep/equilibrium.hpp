// The equilibrium rule that ends a compression, and running a simulation until it holds.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <stdexcept>

#include "gdem/measure/energy.hpp"
#include "gdem/measure/unbalanced_force.hpp"
#include "gdem/measure/void_ratio.hpp"
#include "gdem/prep/cell_damping.hpp"

namespace gdem::prep {

/// A state is in equilibrium when, at `hold` consecutive checks `check_every` steps apart:
///  - every stress-controlled component is within `stress_tolerance` of its target,
///    relative to the largest target component: |sigma_ab - sigma_ext_ab| <= tol max|sigma_ext|;
///  - the unbalanced-force ratio is below `unbalanced_force`;
///  - the kinetic energy of the discs in contact (measure::kinetic_energy_of_touching: a
///    free spin never decays, a rattler in flight is stopped late) is below `kinetic_energy` N
///    sigma0 d^2 (d the mean diameter, sigma0 = max|sigma_ext|): per disc, a velocity of order 1e-4
///    sqrt(sigma0/rho) for the default.
/// Runs that exceed `max_steps` stop and report that equilibrium was not reached.
struct EquilibriumRule {
  double stress_tolerance = 1e-4;
  double unbalanced_force = 1e-3;
  double kinetic_energy = 1e-8;
  std::size_t check_every = 200;
  std::size_t hold = 5;
  std::size_t max_steps = 20'000'000;
};

struct EquilibriumStatus {
  std::size_t steps = 0;      ///< steps taken in this stage
  double stress_error = 0.0;  ///< max |sigma_ab - sigma_ext_ab| / sigma0 over controlled components
  double unbalanced = 0.0;    ///< unbalanced-force ratio
  double kinetic = 0.0;       ///< E_k of the discs in contact / (N sigma0 d^2)
  double pressure = 0.0;      ///< (sigma_xx + sigma_yy) / 2
  double void_ratio = 0.0;
  std::size_t passed = 0;  ///< consecutive checks that met the rule
  bool converged = false;
};

template <class Sim>
EquilibriumStatus equilibrium_status(const Sim& sim) {
  const auto& ctl = sim.cell().control();
  const Mat2 sigma = sim.stress();
  const double sigma0 = ctl.target_stress.cwiseAbs().maxCoeff();
  EquilibriumStatus st;
  for (int a = 0; a < 2; ++a)
    for (int b = 0; b < 2; ++b)
      if (ctl.is_stress(a, b))
        st.stress_error =
            std::max(st.stress_error, std::abs(sigma(a, b) - ctl.target_stress(a, b)));
  st.stress_error /= sigma0;
  st.unbalanced = measure::unbalanced_force_ratio(sim);
  const auto& p = sim.particles();
  const double d = measure::mean_diameter(p.radius);
  st.kinetic = measure::kinetic_energy_of_touching(p, measure::touching(sim)) /
               (double(p.size()) * sigma0 * d * d);
  st.pressure = 0.5 * (sigma(0, 0) + sigma(1, 1));
  st.void_ratio = measure::void_ratio(p.radius, sim.cell().area());
  return st;
}

/// Nothing between checks (run_to_equilibrium's default).
struct NoPause {
  void operator()(std::size_t, std::size_t) const {}
};

/// Steps `sim` (whose cell holds the stress targets) until `rule` holds or max_steps pass.
/// At every check the cell's damping is reset to `cell_damping_ratio` of critical for the
/// current contact network (`damp_cell`), and `observe(status)` is called (progress).
/// Checks fall at multiples of check_every steps; where they are further apart than
/// `pause_every`, the steps between them go in runs of at most that many, each followed by
/// `pause(steps, passed)` (the protocol runner's safe point: a checkpoint, a signal answered).
/// A run resumed from a checkpoint continues from the status `from` it had there, between
/// two checks or at one. The runs' lengths do not change the trajectory.
template <class Sim, class Observer, class Pause = NoPause>
EquilibriumStatus run_to_equilibrium(Sim& sim, const EquilibriumRule& rule,
                                     double cell_damping_ratio, Observer&& observe,
                                     const EquilibriumStatus& from = {}, Pause pause = {},
                                     std::size_t pause_every = std::size_t(-1)) {
  if (rule.check_every == 0 || rule.hold == 0 || pause_every == 0)
    throw std::invalid_argument(
        "equilibrium rule: check_every, hold and the pauses' steps must be positive");
  std::size_t steps = from.steps, passed = from.passed;
  EquilibriumStatus st;
  while (steps < rule.max_steps) {
    // (a check's damping is set at its start; a run resumed between checks has it already:
    // the cell's damping is in its state)
    if (steps % rule.check_every == 0) damp_cell(sim, cell_damping_ratio);
    const std::size_t check = (steps / rule.check_every + 1) * rule.check_every;
    while (steps < check) {
      const std::size_t n = std::min(check - steps, pause_every);
      sim.run(n);
      steps += n;
      if (steps < check) pause(steps, passed);
    }
    st = equilibrium_status(sim);
    const bool ok = st.stress_error <= rule.stress_tolerance &&
                    st.unbalanced <= rule.unbalanced_force && st.kinetic <= rule.kinetic_energy;
    passed = ok ? passed + 1 : 0;
    st.steps = steps;
    st.passed = passed;
    st.converged = passed >= rule.hold;
    observe(st);
    if (st.converged) break;
  }
  return st;
}

}  // namespace gdem::prep
