// The half neighbour list every search produces, and the carry-over of contact history.
#pragma once

#include <cstdint>
#include <vector>

#include "gdem/core/types.hpp"

namespace gdem {

/// Candidate pairs (i < j), sorted by i then j. The branch vector of entry k is
/// r_ij = h (s_j - s_i + shift_k): the shift is the integer image offset chosen when the
/// list was built, valid until the next rebuild (positions are wrapped only then).
struct PairList {
  std::vector<std::uint32_t> i;
  std::vector<std::uint32_t> j;
  std::vector<Vec2> shift;

  std::size_t size() const { return i.size(); }
  void clear() {
    i.clear();
    j.clear();
    shift.clear();
  }
  void push(std::uint32_t a, std::uint32_t b, const Vec2& sh) {
    i.push_back(a);
    j.push_back(b);
    shift.push_back(sh);
  }
};

/// Moves per-pair data (contact history) from an old list to a rebuilt one: entries whose
/// pair (i, j) appears in both keep their value, new entries get `fresh`. Both lists are
/// sorted, so this is one linear merge and needs no hash map.
template <class T>
void carry_over(const PairList& from, const std::vector<T>& from_data, const PairList& to,
                std::vector<T>& to_data, const T& fresh = T{}) {
  to_data.assign(to.size(), fresh);
  std::size_t a = 0;
  for (std::size_t b = 0; b < to.size(); ++b) {
    const auto key_b = (std::uint64_t(to.i[b]) << 32) | to.j[b];
    while (a < from.size() && ((std::uint64_t(from.i[a]) << 32) | from.j[a]) < key_b) ++a;
    if (a < from.size() && from.i[a] == to.i[b] && from.j[a] == to.j[b]) to_data[b] = from_data[a];
  }
}

}  // namespace gdem
