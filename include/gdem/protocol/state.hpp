// The state of an assembly independent of any compiled configuration, carried between
// stages (frictionless <-> frictional, fixed <-> controlled cell) and saved to files.
#pragma once

#include <algorithm>
#include <cstdint>
#include <type_traits>
#include <utility>
#include <vector>

#include "gdem/cell/controlled.hpp"
#include "gdem/contact/coulomb_spring.hpp"
#include "gdem/core/minimum_image.hpp"
#include "gdem/core/particles.hpp"

namespace gdem::protocol {

/// A tangential spring of a contact (i < j): the CoulombSpring history.
struct Spring {
  std::uint32_t i, j;
  double u;
};

/// Everything a stage needs to continue exactly where the previous one stopped: disc sizes,
/// reduced positions, fluctuating velocities, spins, the cell and its rate, the tangential
/// springs. Gear's higher derivatives are not carried: each stage re-estimates them from the
/// forces (`Simulation::restart`).
struct State {
  double density = 1.0;
  std::vector<double> radius;
  std::vector<Vec2> s, v;
  std::vector<double> omega;  ///< spins, kept through frictionless stages that ignore them
  Mat2 h = Mat2::Identity();
  Mat2 h_dot = Mat2::Zero();
  std::vector<Spring> springs;
  double time = 0.0;

  std::size_t size() const { return radius.size(); }
};

template <bool R>
Particles<R> to_particles(const State& st) {
  Particles<R> p;
  for (std::size_t i = 0; i < st.size(); ++i) {
    p.add(st.s[i], st.radius[i], st.density);
    p.v[i] = st.v[i];
    if constexpr (R) p.angular.omega[i] = st.omega[i];
  }
  return p;
}

/// Copies a simulation's state back: positions (wrapped), velocities, spins if it rotates,
/// the cell, and the springs of its contacts if its law has them. The clock (`time`) is the
/// caller's to advance.
template <class Sim>
void capture(const Sim& sim, State& st) {
  const auto& p = sim.particles();
  for (std::size_t i = 0; i < p.size(); ++i) {
    st.s[i] = Vec2(wrap_unit(p.s[i].x()), wrap_unit(p.s[i].y()));
    st.v[i] = p.v[i];
    if constexpr (Sim::rotating) st.omega[i] = p.angular.omega[i];
  }
  st.h = sim.cell().h();
  if constexpr (Sim::CellType::deforming)
    st.h_dot = sim.cell().h_dot();
  else
    st.h_dot = Mat2::Zero();
  st.springs.clear();
  if constexpr (std::is_same_v<typename Sim::History, contact::CoulombSpring::History>) {
    const auto& pairs = sim.pairs();
    for (std::size_t k = 0; k < pairs.size(); ++k)
      if (sim.history()[k].u != 0.0)
        st.springs.push_back({pairs.i[k], pairs.j[k], sim.history()[k].u});
  }
}

/// Gives a freshly built simulation the springs of `st` (no-op for laws without them).
template <class Sim>
void load_springs(Sim& sim, const State& st) {
  if constexpr (std::is_same_v<typename Sim::History, contact::CoulombSpring::History>) {
    if (st.springs.empty()) return;
    sim.assign_history([&](std::uint32_t i, std::uint32_t j) {
      // springs are sorted by (i, j): binary search
      auto it =
          std::lower_bound(st.springs.begin(), st.springs.end(), std::pair{i, j},
                           [](const Spring& a, const std::pair<std::uint32_t, std::uint32_t>& b) {
                             return a.i < b.first || (a.i == b.first && a.j < b.second);
                           });
      contact::CoulombSpring::History h{};
      if (it != st.springs.end() && it->i == i && it->j == j) h.u = it->u;
      return h;
    });
  }
}

}  // namespace gdem::protocol
