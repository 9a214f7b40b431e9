// The scene the whole-run benchmarks time (gdem-bench, ab_inprocess): the law's parameters, the
// time step and the study's simple shear, from a state and the settings.
#pragma once

#include <algorithm>
#include <cmath>

#include "gdem/catalogue.hpp"
#include "gdem/measure/inertial_number.hpp"
#include "gdem/measure/void_ratio.hpp"
#include "gdem/protocol/state.hpp"

namespace gdem::bench {

/// gdem-bench's defaults: the LAMMPS comparison's scene (the A-0 packing's law, skin and dt,
/// and the study's simple shear at I = 5e-4).
struct Settings {
  double mu = 0.5, kappa = 1e4, zeta = 0.7, dt_factor = 0.02, skin = 0.05, inertial = 5e-4;
};

/// kN = kappa (sigma0 = 1), the normal damping ratio zeta, and mu for a frictional law.
template <class Law>
typename Law::Params law_params(double kappa, double zeta, double mu) {
  typename Law::Params prm;
  prm.normal.kn = kappa;
  prm.normal.zeta = zeta;
  if constexpr (Law::produces_torque) prm.tangential.mu = mu;
  return prm;
}

/// dt = dt_factor sqrt(m_min / kN).
inline double time_step(const protocol::State& st, double dt_factor, double kappa) {
  const double r_min = *std::min_element(st.radius.begin(), st.radius.end());
  return dt_factor * std::sqrt(st.density * pi * r_min * r_min / kappa);
}

/// Simple shear at sigma_yy = 1 and inertial number I, the cell's mass 10 discs' mean mass.
inline cell::Controlled simple_shear_cell(const protocol::State& st, double inertial) {
  double mass = 0.0;
  for (double r : st.radius) mass += st.density * pi * r * r;
  const double d = measure::mean_diameter(st.radius);
  const double gamma_dot = measure::shear_rate_for(inertial, d, st.density, 1.0);
  return cell::Controlled(
      st.h, cell::Control::simple_shear(gamma_dot, 1.0, 10.0 * mass / double(st.size())));
}

}  // namespace gdem::bench
