// Neighbour search by binning discs on a grid in reduced coordinates (linked cells).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <vector>

#include "gdem/concepts.hpp"
#include "gdem/core/minimum_image.hpp"
#include "gdem/core/pair_list.hpp"

namespace gdem::search {

/// Linked-cell search. Bins are parallelograms of the (possibly sheared) cell in reduced
/// coordinates, nb_k = floor(w_k / range) per direction, with w_k the cell width across
/// faces k and range = 2 R_max + skin; a pair closer than range then lies in adjacent bins
/// (|ds_k| <= |r| / w_k <= 1 / nb_k), so the 3x3 bin stencil is exact in any skew the
/// minimum image allows. Fewer than 3 bins in a direction: every bin is visited once.
/// Rebuilt at every step (skin = 0 gives the exact contact list); the Verlet list reuses it
/// with a skin. Memory is kept between builds: no allocation once the sizes settle.
class CellList {
 public:
  explicit CellList(double skin = 0.0) : skin_(skin) {
    if (!(skin >= 0.0)) throw std::invalid_argument("search: skin must be >= 0");
  }
  bool needs_rebuild(const std::vector<Vec2>&, const Mat2&) const { return true; }
  void invalidate() {}
  double skin() const { return skin_; }

  void build(const std::vector<Vec2>& s, const std::vector<double>& radius, const Mat2& h,
             PairList& list) {
    list.clear();
    const auto n = static_cast<std::uint32_t>(s.size());
    if (n == 0) return;
    const double r_max = *std::max_element(radius.begin(), radius.end());
    const double range = 2.0 * r_max + skin_;
    require_exact_minimum_image(h, range);
    const Vec2 w = cell_widths(h);
    const int nx = std::max(1, static_cast<int>(w.x() / range));
    const int ny = std::max(1, static_cast<int>(w.y() / range));

    head_.assign(std::size_t(nx) * ny, -1);
    next_.resize(n);
    bin_.resize(n);
    for (std::uint32_t i = 0; i < n; ++i) {
      const int bx = std::min(nx - 1, static_cast<int>(s[i].x() * nx));
      const int by = std::min(ny - 1, static_cast<int>(s[i].y() * ny));
      bin_[i] = by * nx + bx;
      next_[i] = head_[bin_[i]];
      head_[bin_[i]] = static_cast<std::int32_t>(i);
    }
    stencil(nx, ox_);
    stencil(ny, oy_);

    for (std::uint32_t i = 0; i < n; ++i) {
      found_.clear();
      const int bx = bin_[i] % nx, by = bin_[i] / nx;
      for (int dy : oy_)
        for (int dx : ox_) {
          const int cx = (bx + dx + nx) % nx, cy = (by + dy + ny) % ny;
          for (auto j = head_[cy * nx + cx]; j >= 0; j = next_[j]) {
            if (std::uint32_t(j) <= i) continue;
            const Vec2 ds = s[j] - s[i];
            const Vec2 shift = image_shift(ds);
            const double reach = radius[i] + radius[j] + skin_;
            if ((h * (ds + shift)).squaredNorm() < reach * reach)
              found_.push_back({std::uint32_t(j), shift});
          }
        }
      std::sort(found_.begin(), found_.end(),
                [](const Found& a, const Found& b) { return a.j < b.j; });
      for (const auto& f : found_) list.push(i, f.j, f.shift);
    }
  }

 private:
  struct Found {
    std::uint32_t j;
    Vec2 shift;
  };
  // Offsets to visit in one direction: -1, 0, 1, or each bin once when there are fewer than 3.
  static void stencil(int nb, std::vector<int>& out) {
    out.clear();
    if (nb >= 3) {
      out = {-1, 0, 1};
    } else {
      for (int k = 0; k < nb; ++k) out.push_back(k);
    }
  }

  double skin_;
  std::vector<std::int32_t> head_, next_;
  std::vector<int> bin_;
  std::vector<int> ox_, oy_;
  std::vector<Found> found_;
};

static_assert(NeighbourSearch<CellList>, "search::CellList must satisfy gdem::NeighbourSearch");

}  // namespace gdem::search
