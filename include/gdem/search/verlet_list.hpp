// Verlet neighbour list in two levels: candidates from a cell list with the skin, and the list
// the kernel evaluates, filtered from them with a thinner skin; each rebuilt only when needed.
#pragma once

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

#include "gdem/concepts.hpp"
#include "gdem/core/pair_list.hpp"
#include "gdem/core/parallel.hpp"
#include "gdem/search/cell_list.hpp"

namespace gdem::search {

/// Verlet list with skin delta, in two levels. Candidates: every pair within R_i + R_j +
/// delta, found by a cell list. The list the driver evaluates: the candidates within
/// R_i + R_j + delta_in, for an inner skin delta_in <= delta, filtered from the candidates
/// (one pass over them) while they still hold every such pair. Each level is reused until it
/// could miss a pair that the level below needs:
///
///   the list:       2 max_i |h (s_i - s_i^list)| + ||h h_list^-1 - I||_F (2 R_max + delta_in)
///                   >= delta_in
///   the candidates: 2 max_i |h (s_i - s_i^cand)| + ||h h_cand^-1 - I||_F (2 R_max + delta)
///                   >= delta - delta_in
///
/// The first term bounds the fluctuating displacement of two discs, the second the affine
/// stretch of any pair vector by the cell's deformation since the build (a pair farther
/// than 2 R_max + delta at the build cannot then come closer than R_i + R_j). Positions
/// are not wrapped between builds, so s - s^build is the true displacement; the driver wraps
/// them before every build, and the candidates' references and image shifts follow (a disc
/// moves far less than half the cell between builds).
///
/// A pair in the skin costs the contact kernel as much as a touching one, and in a dense
/// packing a skin of 0.05 d holds a third more pairs than touch; a list rebuilt from the
/// candidates costs a few steps. The inner skin is therefore chosen from the lists' lives
/// (`automatic`, the default): delta / 2^k, k from 0 to 5, starting at delta / 32; after a
/// list that lived fewer than `short_life` steps the inner skin doubles, after one that lived
/// more than `long_life` it halves. It depends only on the steps between builds (the driver
/// tells the step, `note_step`), so a run's trajectory does not depend on timing or threads.
/// A given inner skin (delta_in = delta: one level, as a plain Verlet list) is kept as given.
/// Which pairs the list holds never depends on when the candidates were built: they are the
/// pairs within R_i + R_j + delta_in at the list's build, with their nearest image.
class VerletList {
 public:
  static constexpr double automatic = -1.0;
  /// The adaptive rule's bounds on a list's life, in steps: shorter, it rebuilds too often
  /// for its savings (a rebuild from the candidates costs about 2-3 steps at N = 5041, and a
  /// round of waves that meets one is undone); longer, a thinner skin is affordable.
  static constexpr std::size_t short_life = 100, long_life = 800, thinnest = 5;

  explicit VerletList(double skin, double inner = automatic)
      : builder_(skin), adaptive_(inner == automatic), level_(adaptive_ ? thinnest : 0) {
    if (!(skin > 0.0)) throw std::invalid_argument("search: a Verlet list needs a positive skin");
    if (!adaptive_ && !(inner > 0.0 && inner <= skin))
      throw std::invalid_argument("search: a Verlet list's inner skin must be in (0, skin]");
    inner_ = adaptive_ ? std::ldexp(skin, -int(level_)) : inner;
  }

  double skin() const { return builder_.skin(); }
  /// The skin of the list the driver evaluates (<= skin()).
  double inner_skin() const { return inner_; }
  void invalidate() {
    valid_ = false;
    candidates_valid_ = false;
  }
  std::size_t builds() const { return builds_; }
  /// How many of the builds also rebuilt the candidates from the cells.
  std::size_t candidate_builds() const { return candidate_builds_; }
  /// The step at which the next build happens (the driver's count), for the adaptive rule.
  void note_step(std::size_t step) {
    step_ = step;
    noted_ = true;
  }

  /// The reference of the displacement criterion, kept by checkpoints (io/archive.hpp); the
  /// candidates are not kept (rebuilt after loading: the list does not depend on them).
  template <class Ar>
  void visit_state(Ar& ar) {
    ar("s_build", s_build_);
    ar("h_build_inv", h_build_inv_);
    ar("r_max", r_max_);
    ar("valid", valid_);
    ar("builds", builds_);
    ar("inner_level", level_);
    ar("built_step", built_step_);
    if constexpr (Ar::loading) {
      ar.require(level_ <= thinnest, "inner_level", "must be at most 5");
      if (adaptive_) inner_ = std::ldexp(skin(), -int(level_));
      candidates_valid_ = false;
    }
  }

  /// Told the size of a team of threads before it starts (Simulation::set_threads > 1).
  void prepare_team(int threads) {
    if (slots_.size() != std::size_t(threads)) slots_.assign(std::size_t(threads), Slot{});
  }

  /// Whether the list may miss a contact: the list's validity, the cell's stretch and every
  /// disc's displacement since the build. In a team every thread calls it, and each checks
  /// every disc once all have moved theirs (a barrier first).
  bool needs_rebuild(const std::vector<Vec2>& s, const Mat2& h) const {
    if (parallel::team_size() > 1) {
      GDEM_PRAGMA(omp barrier)
    }
    return past_limit(s, h, 0, s.size()) > 0;
  }

  /// The same test with the displacements of discs [begin, end) alone (the list's validity
  /// and the cell's stretch for the whole): any block saying yes means needs_rebuild would.
  /// What one thread running steps as waves asks of each block it has moved
  /// (Simulation::set_wavefront). In a team prepared for (prepare_team) every thread calls it
  /// with its own block, the blocks covering the discs, without waiting for the others to have
  /// moved theirs: each thread's count of discs past the limit goes to its slot, and after a
  /// barrier every thread adds the same counts, the answer for the whole (the one barrier of
  /// the call: each thread's slot has two halves, used by alternate calls, so a call never
  /// overwrites what a slower thread still reads from the call before).
  bool needs_rebuild(const std::vector<Vec2>& s, const Mat2& h, std::size_t begin,
                     std::size_t end) const {
    const auto team = std::size_t(parallel::team_size());
    if (team <= 1) return past_limit(s, h, begin, end) > 0;
    if (slots_.size() < team) return needs_rebuild(s, h);  // (a team not prepared for)
    if (limit_squared(s.size(), h) < 0.0) return true;     // (the same on every thread: no barrier)
    Slot& mine = slots_[std::size_t(parallel::team_rank())];
    const unsigned half = mine.calls++ & 1u;  // (every thread of a team makes the same calls)
    mine.past[half] = past_limit(s, h, begin, end);
    barrier_.wait();
    unsigned count = 0;
    for (std::size_t u = 0; u < team; ++u) count += slots_[u].past[half];
    return count > 0;
  }

  /// The block test for the discs [begin, end) alone, with no exchange between a team's
  /// threads: what each thread of a round of waves asks of the blocks it moves (one thread's,
  /// or a team's, Simulation::set_wavefront), a round undone by any block's yes.
  bool block_past_limit(const std::vector<Vec2>& s, const Mat2& h, std::size_t begin,
                        std::size_t end) const {
    return past_limit(s, h, begin, end) > 0;
  }

  void build(const std::vector<Vec2>& s, const std::vector<double>& radius, const Mat2& h,
             PairList& list) {
    if (adaptive_ && valid_ && noted_ && step_ >= built_step_) {  // (retired by its criterion)
      const std::size_t life = step_ - built_step_;
      if (life < short_life && level_ > 0) --level_;
      if (life > long_life && level_ < thinnest) ++level_;
      inner_ = std::ldexp(skin(), -int(level_));
    }
    r_max_ = radius.empty() ? 0.0 : *std::max_element(radius.begin(), radius.end());
    if (inner_ >= skin()) {
      builder_.build(s, radius, h, list);
      candidates_valid_ = false;
    } else {
      if (!candidates_hold(s, h)) {
        builder_.build(s, radius, h, candidates_);
        s_cand_ = s;
        h_cand_inv_ = h.inverse();
        candidates_valid_ = true;
        ++candidate_builds_;
      }
      filter(s, radius, h, list);
    }
    s_build_ = s;
    h_build_inv_ = h.inverse();
    built_step_ = step_;
    noted_ = false;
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
    const double margin = inner_ - stretch * (2.0 * r_max_ + inner_);
    return margin <= 0.0 ? -1.0 : 0.25 * margin * margin;
  }
  // The discs of [begin, end) past the criterion (1 whatever the discs where there is none).
  unsigned past_limit(const std::vector<Vec2>& s, const Mat2& h, std::size_t begin,
                      std::size_t end) const {
    const double limit2 = limit_squared(s.size(), h);
    if (limit2 < 0.0) return 1;
    const Past past(s, s_build_, h, limit2);
    unsigned count = 0;
    for (std::size_t i = begin; i < end; ++i) count += past(i);
    return count;
  }
  // Whether the candidates still hold every pair within R_i + R_j + inner_ (the criterion
  // above); if so, their references and shifts are moved to the discs as the driver wrapped
  // them: disc d's integer offset c_d = round(s_d - s_d^cand) (its true displacement is far
  // below half the cell), s^cand += c, shift_k += c_i - c_j.
  bool candidates_hold(const std::vector<Vec2>& s, const Mat2& h) {
    if (!candidates_valid_ || s.size() != s_cand_.size()) return false;
    const double stretch = (h * h_cand_inv_ - Mat2::Identity()).norm();
    const double margin = skin() - inner_ - stretch * (2.0 * r_max_ + skin());
    if (margin <= 0.0) return false;
    wrap_.resize(s.size());
    unsigned past = 0, wrapped = 0;
    for (std::size_t d = 0; d < s.size(); ++d) {
      // (s in [0, 1) and s^cand within a true displacement of it: c is -1, 0 or 1)
      const Vec2 ds = s[d] - s_cand_[d];
      const Vec2 c(double(ds.x() > 0.5) - double(ds.x() < -0.5),
                   double(ds.y() > 0.5) - double(ds.y() < -0.5));
      wrap_[d] = c;
      wrapped += c.x() != 0.0 || c.y() != 0.0;
      past += 4.0 * (h * (ds - c)).squaredNorm() >= margin * margin;
    }
    if (past > 0) return false;
    if (wrapped > 0) {
      for (std::size_t d = 0; d < s.size(); ++d) s_cand_[d] += wrap_[d];
      for (std::size_t k = 0; k < candidates_.size(); ++k)
        candidates_.shift[k] += wrap_[candidates_.i[k]] - wrap_[candidates_.j[k]];
    }
    return true;
  }
  // The candidates within R_i + R_j + inner_, in their order (sorted).
  void filter(const std::vector<Vec2>& s, const std::vector<double>& radius, const Mat2& h,
              PairList& list) const {
    // (written in place, then kept or overwritten: no branch on the distance)
    const std::size_t m = candidates_.size();
    list.i.resize(m);
    list.j.resize(m);
    list.shift.resize(m);
    std::size_t n = 0;
    for (std::size_t k = 0; k < m; ++k) {
      const auto i = candidates_.i[k], j = candidates_.j[k];
      const double reach = radius[i] + radius[j] + inner_;
      list.i[n] = i;
      list.j[n] = j;
      list.shift[n] = candidates_.shift[k];
      n += (h * (s[j] - s[i] + candidates_.shift[k])).squaredNorm() < reach * reach;
    }
    list.i.resize(n);
    list.j.resize(n);
    list.shift.resize(n);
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
  bool adaptive_;
  std::size_t level_;  ///< inner_ = skin / 2^level_ (adaptive)
  double inner_;
  std::vector<Vec2> s_build_;
  Mat2 h_build_inv_ = Mat2::Identity();
  double r_max_ = 0.0;
  bool valid_ = false;
  std::size_t builds_ = 0;
  std::size_t step_ = 0, built_step_ = 0;  ///< the driver's step now and at the list's build
  bool noted_ = false;                     ///< whether step_ was told since the last build
  PairList candidates_;                    ///< the pairs within R_i + R_j + skin
  std::vector<Vec2> s_cand_, wrap_;        ///< their reference, and each disc's wrap (scratch)
  Mat2 h_cand_inv_ = Mat2::Identity();
  bool candidates_valid_ = false;
  std::size_t candidate_builds_ = 0;
  struct alignas(64) Slot {  // (a cache line each: only its thread writes it)
    unsigned past[2] = {0, 0};
    unsigned calls = 0;
  };
  mutable std::vector<Slot> slots_;    ///< one per thread of a team
  mutable parallel::Barrier barrier_;  ///< the team's, for the counts in the slots
};

static_assert(NeighbourSearch<VerletList>, "search::VerletList must satisfy gdem::NeighbourSearch");

}  // namespace gdem::search
