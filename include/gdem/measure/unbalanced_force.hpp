// Unbalanced-force ratio: how far the discs are from static equilibrium.
#pragma once

#include <cstddef>

namespace gdem::measure {

/// Unbalanced-force ratio = (mean over discs of |F_i|) / (mean over contacts of |f_c|),
/// F_i the net contact force on disc i, f_c the force of contact c (normal and tangential).
/// 0 in static equilibrium; 0 as well when there are no contacts.
template <class Sim>
double unbalanced_force_ratio(const Sim& sim) {
  const auto& p = sim.particles();
  double net = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) net += p.f[i].norm();
  double sum_c = 0.0;
  std::size_t nc = 0;
  sim.for_each_contact([&](auto, auto, const auto&, const auto& f) {
    sum_c += f.norm();
    ++nc;
  });
  if (nc == 0 || p.size() == 0) return 0.0;
  return (net / double(p.size())) / (sum_c / double(nc));
}

}  // namespace gdem::measure
