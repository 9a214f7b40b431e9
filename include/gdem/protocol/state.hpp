// The state of an assembly independent of any compiled configuration, carried between
// stages (frictionless <-> frictional, fixed <-> controlled cell) and saved to files.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <type_traits>
#include <utility>
#include <vector>

#include "gdem/cell/controlled.hpp"
#include "gdem/contact/coulomb_spring.hpp"
#include "gdem/core/minimum_image.hpp"
#include "gdem/core/particles.hpp"
#include "gdem/io/json_reader.hpp"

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

/// The discs of `st` renumbered: disc k of the result is disc perm[k] of `st`; the springs
/// follow their discs (each pair named low index first, sorted again by (i, j)).
inline State renumbered(const State& st, const std::vector<std::uint32_t>& perm) {
  const std::size_t n = st.size();
  if (perm.size() != n) throw std::invalid_argument("renumbered: one index per disc");
  std::vector<std::uint32_t> to(n, std::uint32_t(n));
  for (std::size_t k = 0; k < n; ++k) {
    if (perm[k] >= n || to[perm[k]] != n)
      throw std::invalid_argument("renumbered: not a permutation");
    to[perm[k]] = std::uint32_t(k);
  }
  State t = st;
  for (std::size_t k = 0; k < n; ++k) {
    t.radius[k] = st.radius[perm[k]];
    t.s[k] = st.s[perm[k]];
    t.v[k] = st.v[perm[k]];
    t.omega[k] = st.omega[perm[k]];
  }
  for (auto& sp : t.springs) {
    const std::uint32_t a = to[sp.i], b = to[sp.j];
    sp.i = std::min(a, b);
    sp.j = std::max(a, b);
  }
  std::sort(t.springs.begin(), t.springs.end(), [](const Spring& a, const Spring& b) {
    return a.i < b.i || (a.i == b.i && a.j < b.j);
  });
  return t;
}

/// The rows' height in mean diameters for n discs (shorter from gdem::large_sample on). Measured on
/// the A-0 packing tiled (docs/performance.md, "The spatial order's rows"): from N = 45369 to
/// 988036, rows 0.6 of a mean diameter high ran 1.08-1.19x faster than one diameter with waves,
/// 0.99-1.49x one step at a time and 1.02-1.35x on two threads (N = 504100, 80656), and the waves'
/// lag (the widest entry) fell by a quarter, so that the automatic choice took 11 steps in flight
/// at N = 504100 and 8 at 988036 (8 and 6 with the rows one diameter high, in the same A/B runs);
/// at N = 5041 they ran 0.973-0.978x as fast, and at 20164 alike. Other heights moved the cost
/// erratically one step at a time (0.75 of a diameter: 1.42x at N = 45369, 0.84x at 181476 and
/// 988036), which is not understood: the two heights here are the measured ones, not a rule.
inline double row_height(std::size_t n) {
  return n < large_sample ? 1.0 : 0.6;
}

/// The order that puts discs near in space near in memory: rows of square cells row_height
/// mean diameters high (one; 0.6 in large samples), each row's cells along x, discs in a cell
/// in their present order. The rows are taken folded, 0, R-1, 1, R-2, 2, ..., so that rows next
/// to each other in the cell, the first and the last (across the periodic boundary) too, are
/// two rows apart in memory; every other row is reversed, so the path through the cell is
/// continuous. Every pair of neighbours is then within a few rows' discs of each other in the
/// arrays (no pair spans the arrays, which one thread's waves rely on:
/// Simulation::set_wavefront), the contact kernel finds a disc's neighbours in cache, and a
/// team of threads (static blocks of discs and of the pair list) shares only the discs at its
/// blocks' edges. Idempotent: a sorted state sorts to itself.
inline std::vector<std::uint32_t> spatial_order(const State& st) {
  const std::size_t n = st.size();
  std::vector<std::uint32_t> perm(n);
  for (std::size_t k = 0; k < n; ++k) perm[k] = std::uint32_t(k);
  if (n == 0) return perm;
  double mean_r = 0.0;
  for (double r : st.radius) mean_r += r;
  const double d = row_height(n) * 2.0 * mean_r / double(n);
  if (!(d > 0.0)) return perm;  // zero radii: no length to sort by, the order is kept
  // the cell's height and width across (|h e_y| component, area / height)
  const double height = std::abs(st.h(1, 1)), width = std::abs(st.h.determinant()) / height;
  // (clamped before the cast: a degenerate cell gives one row, a huge one at most 2^20)
  auto count = [](double x) { return x >= 1.0 ? long(std::min(x, 1048576.0)) : 1L; };
  const long rows = count(height / d), cols = count(width / d);
  std::vector<long> key(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    const Vec2 u(wrap_unit(st.s[i].x()), wrap_unit(st.s[i].y()));
    if (!u.allFinite()) continue;  // (refused elsewhere; here only kept from undefined casts)
    const long r = std::min(rows - 1, long(u.y() * double(rows)));
    const long c = std::min(cols - 1, long(u.x() * double(cols)));
    const long row = 2 * r < rows ? 2 * r : 2 * (rows - 1 - r) + 1;  // (folded)
    key[i] = row * cols + (row % 2 ? cols - 1 - c : c);
  }
  std::stable_sort(perm.begin(), perm.end(),
                   [&](std::uint32_t a, std::uint32_t b) { return key[a] < key[b]; });
  return perm;
}

/// Refuses a state with two discs at the same place (the same reduced position, wrapped into
/// the cell: a contact between them would have no normal): an InputError at `where` naming
/// the first such pair in the order of their positions, as `which` numbered from `first`.
inline void require_distinct_positions(const State& st, const std::string& where,
                                       const std::string& which = "discs", std::size_t first = 0) {
  const std::size_t n = st.size();
  std::vector<Vec2> u(n);
  std::vector<std::uint32_t> order(n);
  for (std::size_t i = 0; i < n; ++i) {
    u[i] = Vec2(wrap_unit(st.s[i].x()), wrap_unit(st.s[i].y()));
    order[i] = std::uint32_t(i);
  }
  const auto before = [&](std::uint32_t a, std::uint32_t b) {
    return u[a].x() < u[b].x() || (u[a].x() == u[b].x() && u[a].y() < u[b].y());
  };
  std::sort(order.begin(), order.end(), before);
  for (std::size_t k = 1; k < n; ++k) {
    const std::uint32_t a = std::min(order[k - 1], order[k]), b = std::max(order[k - 1], order[k]);
    if (u[a] == u[b])
      throw io::InputError(where, which + " " + std::to_string(a + first) + " and " +
                                      std::to_string(b + first) +
                                      " are at the same place: a contact between them would "
                                      "have no normal");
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
