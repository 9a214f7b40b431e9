// Neighbour search by testing every pair: O(N^2), the reference the others are tested against.
#pragma once

#include <algorithm>
#include <cstdint>
#include <vector>

#include "gdem/concepts.hpp"
#include "gdem/core/minimum_image.hpp"
#include "gdem/core/pair_list.hpp"

namespace gdem::search {

/// Tests all N(N-1)/2 pairs at every step and keeps those that overlap
/// (|r_ij| < R_i + R_j, minimum image). Exact by construction; use it for tests and tiny N.
class BruteForce {
 public:
  bool needs_rebuild(const std::vector<Vec2>&, const Mat2&) const { return true; }
  void invalidate() {}
  double skin() const { return 0.0; }

  void build(const std::vector<Vec2>& s, const std::vector<double>& radius, const Mat2& h,
             PairList& list) const {
    list.clear();
    double r_max = 0.0;
    for (double r : radius) r_max = std::max(r_max, r);
    require_exact_minimum_image(h, 2.0 * r_max);
    const auto n = static_cast<std::uint32_t>(s.size());
    for (std::uint32_t i = 0; i < n; ++i)
      for (std::uint32_t j = i + 1; j < n; ++j) {
        const Vec2 ds = s[j] - s[i];
        const Vec2 shift = image_shift(ds);
        const double reach = radius[i] + radius[j];
        if ((h * (ds + shift)).squaredNorm() < reach * reach) list.push(i, j, shift);
      }
  }
};

static_assert(NeighbourSearch<BruteForce>, "search::BruteForce must satisfy gdem::NeighbourSearch");

}  // namespace gdem::search
