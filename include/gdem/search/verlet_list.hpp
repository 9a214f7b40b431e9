// Verlet neighbour list: a cell-list build with a skin, rebuilt only when discs moved enough.
#pragma once

#include <algorithm>
#include <vector>

#include "gdem/concepts.hpp"
#include "gdem/core/pair_list.hpp"
#include "gdem/core/parallel.hpp"
#include "gdem/search/cell_list.hpp"

namespace gdem::search {

/// Verlet list with skin delta. Built by a cell list with range R_i + R_j + delta, and
/// reused until a contact could be missing:
///
///   2 max_i |h (s_i - s_i^build)| + ||h h_build^-1 - I||_F (2 R_max + delta) >= delta
///
/// The first term bounds the fluctuating displacement of two discs, the second the affine
/// stretch of any pair vector by the cell's deformation since the build (a pair farther
/// than 2 R_max + delta at the build cannot then come closer than R_i + R_j). Positions
/// are not wrapped between builds, so s - s^build is the true displacement.
class VerletList {
 public:
  explicit VerletList(double skin) : builder_(skin) {
    if (!(skin > 0.0)) throw std::invalid_argument("search: a Verlet list needs a positive skin");
  }

  double skin() const { return builder_.skin(); }
  void invalidate() { valid_ = false; }
  std::size_t builds() const { return builds_; }

  /// The reference of the displacement criterion, kept by checkpoints (io/archive.hpp).
  template <class Ar>
  void visit_state(Ar& ar) {
    ar("s_build", s_build_);
    ar("h_build_inv", h_build_inv_);
    ar("r_max", r_max_);
    ar("valid", valid_);
    ar("builds", builds_);
  }

  /// Told the size of a team of threads before it starts (Simulation::set_threads > 1).
  void prepare_team(int threads) {
    if (slots_.size() != std::size_t(threads)) slots_.assign(std::size_t(threads), Slot{});
  }

  /// In a team prepared for (prepare_team) every thread calls this: the displacement check
  /// is shared out in static blocks, each thread's count of discs past the limit goes to its
  /// slot, and after a barrier every thread adds the same counts (the one barrier of the
  /// call: each thread's slot has two halves, used by alternate calls, so a call never
  /// overwrites what a slower thread still reads from the call before). Outside a team it
  /// runs whole.
  bool needs_rebuild(const std::vector<Vec2>& s, const Mat2& h) const {
    const double limit2 = limit_squared(s.size(), h);
    if (limit2 < 0.0) return true;  // (the same answer on every thread: no barrier)
    const Past past(s, s_build_, h, limit2);
    unsigned count = 0;
    const std::size_t n = s.size();
    const auto team = std::size_t(parallel::team_size());
    if (team > 1 && slots_.size() >= team) {
      GDEM_FOR_EACH_DISC_NOWAIT
      for (std::size_t i = 0; i < n; ++i) count += past(i);
      Slot& mine = slots_[std::size_t(parallel::team_rank())];
      const unsigned half = mine.calls++ & 1u;  // (every thread of a team makes the same calls)
      mine.past[half] = count;
      GDEM_PRAGMA(omp barrier)
      count = 0;
      for (std::size_t u = 0; u < team; ++u) count += slots_[u].past[half];
    } else {
      // (a team not prepared for: each thread checks every disc, once all have moved them)
      if (team > 1) {
        GDEM_PRAGMA(omp barrier)
      }
      for (std::size_t i = 0; i < n; ++i) count += past(i);
    }
    return count > 0;
  }

  /// The same test for discs [begin, end) alone (the list's validity and the cell's stretch
  /// for the whole): what one thread running steps as waves asks of each block it has moved
  /// (Simulation::set_wavefront). Any block saying yes means needs_rebuild would.
  bool needs_rebuild(const std::vector<Vec2>& s, const Mat2& h, std::size_t begin,
                     std::size_t end) const {
    const double limit2 = limit_squared(s.size(), h);
    if (limit2 < 0.0) return true;
    const Past past(s, s_build_, h, limit2);
    unsigned count = 0;
    for (std::size_t i = begin; i < end; ++i) count += past(i);
    return count > 0;
  }

  void build(const std::vector<Vec2>& s, const std::vector<double>& radius, const Mat2& h,
             PairList& list) {
    builder_.build(s, radius, h, list);
    s_build_ = s;
    h_build_inv_ = h.inverse();
    r_max_ = radius.empty() ? 0.0 : *std::max_element(radius.begin(), radius.end());
    valid_ = true;
    ++builds_;
  }

 private:
  // The criterion as 4 |h (s_i - s_i^build)|^2 >= margin^2, its right side for n discs in the
  // cell h; negative where the list must be rebuilt whatever the discs (not built for them,
  // or the stretch leaves no margin). A count of the discs past it vectorises, where a
  // running maximum does not (a non-finite displacement counts as none, as it did in the
  // maximum; check_health reports it).
  double limit_squared(std::size_t n, const Mat2& h) const {
    if (!valid_ || n != s_build_.size()) return -1.0;
    const double stretch = (h * h_build_inv_ - Mat2::Identity()).norm();
    const double margin = skin() - stretch * (2.0 * r_max_ + skin());
    return margin <= 0.0 ? -1.0 : 0.25 * margin * margin;
  }
  // Whether disc i is past the limit.
  struct Past {
    const double *now, *then;  // (x0 y0 x1 ...)
    double h00, h01, h10, h11, limit2;
    Past(const std::vector<Vec2>& s, const std::vector<Vec2>& s_build, const Mat2& h, double l2)
        : now(reinterpret_cast<const double*>(s.data())),
          then(reinterpret_cast<const double*>(s_build.data())),
          h00(h(0, 0)),
          h01(h(0, 1)),
          h10(h(1, 0)),
          h11(h(1, 1)),
          limit2(l2) {}
    unsigned operator()(std::size_t i) const {
      const double dx = now[2 * i] - then[2 * i], dy = now[2 * i + 1] - then[2 * i + 1];
      const double rx = h00 * dx + h01 * dy, ry = h10 * dx + h11 * dy;
      return rx * rx + ry * ry >= limit2;
    }
  };
  CellList builder_;
  std::vector<Vec2> s_build_;
  Mat2 h_build_inv_ = Mat2::Identity();
  double r_max_ = 0.0;
  bool valid_ = false;
  std::size_t builds_ = 0;
  struct alignas(64) Slot {  // (a cache line each: only its thread writes it)
    unsigned past[2] = {0, 0};
    unsigned calls = 0;
  };
  mutable std::vector<Slot> slots_;  ///< one per thread of a team
};

static_assert(NeighbourSearch<VerletList>, "search::VerletList must satisfy gdem::NeighbourSearch");

}  // namespace gdem::search
