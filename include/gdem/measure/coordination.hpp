// Contact counts, coordination numbers Z and Z*, and the rattler fraction x0.
#pragma once

#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

namespace gdem::measure {

struct Coordination {
  std::size_t contacts = 0;       ///< N_C: force-carrying contacts (fN > 0)
  double z = 0.0;                 ///< Z = 2 N_C / N
  std::size_t rattlers = 0;       ///< discs removed as rattlers
  double rattler_fraction = 0.0;  ///< x0 = rattlers / N
  std::size_t contacts_star = 0;  ///< N_C*: contacts between non-rattlers
  double z_star = 0.0;            ///< Z* = 2 N_C* / N*, N* = N - rattlers (0 if N* = 0)
};

/// The rattler rule: in equilibrium a disc needs at least 3 contacts without friction and
/// 2 with friction (mu > 0) to carry force.
inline int min_contacts_for(double mu) {
  return mu > 0.0 ? 2 : 3;
}

/// Counts contacts and removes rattlers iteratively: a disc with fewer than `min_contacts`
/// contacts among the remaining discs is a rattler; removing it lowers its neighbours'
/// counts, which may make them rattlers in turn, until no disc changes. `contacts` are the
/// force-carrying pairs (i, j).
inline Coordination coordination(
    std::size_t n, const std::vector<std::pair<std::uint32_t, std::uint32_t>>& contacts,
    int min_contacts) {
  Coordination c;
  c.contacts = contacts.size();
  if (n == 0) return c;
  c.z = 2.0 * double(contacts.size()) / double(n);

  std::vector<int> count(n, 0);
  std::vector<std::vector<std::uint32_t>> adj(n);
  for (const auto& [i, j] : contacts) {
    ++count[i];
    ++count[j];
    adj[i].push_back(j);
    adj[j].push_back(i);
  }
  std::vector<char> removed(n, 0);
  std::vector<std::uint32_t> queue;
  for (std::uint32_t i = 0; i < n; ++i)
    if (count[i] < min_contacts) {
      removed[i] = 1;
      queue.push_back(i);
    }
  std::size_t lost_contacts = 0;
  while (!queue.empty()) {
    const auto i = queue.back();
    queue.pop_back();
    for (auto j : adj[i]) {
      if (removed[j] == 2) continue;  // that contact was already counted when j left
      ++lost_contacts;
      if (!removed[j] && --count[j] < min_contacts) {
        removed[j] = 1;
        queue.push_back(j);
      }
    }
    removed[i] = 2;  // fully processed: its contacts are gone
  }
  std::size_t r = 0;
  for (auto x : removed) r += x != 0;
  c.rattlers = r;
  c.rattler_fraction = double(r) / double(n);
  c.contacts_star = contacts.size() - lost_contacts;
  const std::size_t n_star = n - r;
  c.z_star = n_star ? 2.0 * double(c.contacts_star) / double(n_star) : 0.0;
  return c;
}

/// Coordination of a simulation's last force evaluation.
template <class Sim>
Coordination coordination(const Sim& sim) {
  std::vector<std::pair<std::uint32_t, std::uint32_t>> pairs;
  sim.for_each_contact([&](auto i, auto j, const auto&, const auto&) { pairs.emplace_back(i, j); });
  return coordination(sim.particles().size(), pairs,
                      min_contacts_for(sim.law().friction_coefficient()));
}

}  // namespace gdem::measure
