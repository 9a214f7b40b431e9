// Inertial number of a shear flow.
#pragma once

#include <cmath>

namespace gdem::measure {

/// I = gamma_dot d sqrt(rho / sigma): the ratio of the time to rearrange a disc of
/// diameter d under pressure sigma to the shear time 1/gamma_dot. Quasi-static below ~1e-3.
inline double inertial_number(double gamma_dot, double diameter, double density, double sigma) {
  return gamma_dot * diameter * std::sqrt(density / sigma);
}

/// The shear rate that gives inertial number I.
inline double shear_rate_for(double inertial, double diameter, double density, double sigma) {
  return inertial / (diameter * std::sqrt(density / sigma));
}

}  // namespace gdem::measure
