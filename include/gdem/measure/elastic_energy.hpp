// Elastic energy stored in the normal springs of linear contacts.
#pragma once

namespace gdem::measure {

/// E_n = sum_c kN h_c^2 / 2 over force-carrying contacts, h_c = R_i + R_j - |r_ij|, for
/// laws whose normal spring is linear with stiffness law.normal_stiffness(). With the
/// kinetic energy it is the conserved energy of an undamped frictionless assembly.
template <class Sim>
double normal_elastic_energy(const Sim& sim) {
  const double kn = sim.law().normal_stiffness();
  const auto& rad = sim.particles().radius;
  double e = 0.0;
  sim.for_each_contact([&](auto i, auto j, const auto& r, const auto&) {
    const double h = rad[i] + rad[j] - r.norm();
    e += 0.5 * kn * h * h;
  });
  return e;
}

}  // namespace gdem::measure
