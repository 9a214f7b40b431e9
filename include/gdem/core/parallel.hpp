// Work sharing for OpenMP builds (-fopenmp): a Simulation with set_threads(n > 1) runs each
// step in a team of threads, each thread its own blocks of discs and of pair-list entries
// (Balance). Without OpenMP the pragmas vanish and a team is the calling thread alone.
#pragma once

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <vector>

#ifdef _OPENMP
#include <omp.h>
#define GDEM_PRAGMA(x) _Pragma(#x)
#else
#define GDEM_PRAGMA(x)
#endif

/// Marks the next loop as shared out in static blocks among the team (an orphaned `omp for`,
/// with its barrier at the end): the same block of discs goes to the same thread every time.
/// Outside a parallel region the loop runs whole on the calling thread.
#define GDEM_FOR_EACH_DISC GDEM_PRAGMA(omp for schedule(static))

namespace gdem::parallel {

/// Whether this build has OpenMP.
#ifdef _OPENMP
inline constexpr bool available = true;
inline int team_size() {
  return omp_get_num_threads();
}
inline int team_rank() {
  return omp_get_thread_num();
}
/// Whether the caller runs inside an active parallel region (a team of more than one).
inline bool in_parallel() {
  return omp_in_parallel() != 0;
}
#else
inline constexpr bool available = false;
inline int team_size() {
  return 1;
}
inline int team_rank() {
  return 0;
}
inline bool in_parallel() {
  return false;
}
#endif

/// One turn of a spinning wait (x86's `pause`, which lets the core's other work go on; none
/// elsewhere).
inline void pause() {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#endif
}

/// A barrier for the team of the enclosing parallel region: every thread of the team calls
/// wait(), as with `omp barrier`, and it orders memory as `omp barrier` does (what a thread
/// wrote before its wait() is seen by every thread after theirs). Arriving threads count on
/// one cache line and the last one moves a generation on another; the others spin on it for
/// about 1024 `pause`s (some 25 us), then sleep until the last one wakes them (a team larger
/// than the free CPUs, a CPU taken away by the machine). On the project's VM (2 vCPUs) a
/// crossing of two threads costs 0.45 us against 1.6 us for libgomp's `omp barrier`, with
/// either wait policy; a step of the A-0 packing (5041 discs) on two threads, about 45 us,
/// has two (the Verlet list's rebuild test and the end of the contacts): docs/performance.md,
/// Two threads. Outside a team, or in a team of one, wait() returns at once. A copy is a new
/// barrier (a crossing's state is not copied).
class Barrier {
 public:
  Barrier() = default;
  Barrier(const Barrier&) noexcept {}
  Barrier& operator=(const Barrier&) noexcept { return *this; }

  void wait() {
    wait([] {});
  }
  /// The same, with `last()` run by the last thread to arrive while the others still wait:
  /// what it writes is seen by every thread after the crossing, and nothing else runs beside
  /// it (std::barrier's completion step). In a team of one it runs at once.
  template <class Last>
  void wait(Last&& last) {
    const auto team = unsigned(team_size());
    if (team <= 1) return last();
    // (the generation cannot move on before this thread arrives)
    const unsigned generation = generation_.load(std::memory_order_acquire);
    if (arrived_.fetch_add(1, std::memory_order_acq_rel) + 1 == team) {
      last();
      arrived_.store(0, std::memory_order_relaxed);  // (before the release below)
      generation_.store(generation + 1, std::memory_order_release);
      generation_.notify_all();
      return;
    }
    for (unsigned spins = 0; generation_.load(std::memory_order_acquire) == generation; ++spins) {
      if (spins < spin_limit) {
        pause();
      } else {
        generation_.wait(generation, std::memory_order_acquire);  // (sleeps until notified)
      }
    }
  }

 private:
  static constexpr unsigned spin_limit = 1024;
  alignas(64) std::atomic<unsigned> arrived_{0};
  alignas(64) std::atomic<unsigned> generation_{0};  // (a line of its own: read by the spinners)
};

/// A cheap clock for the team's own timings (the time-stamp counter on x86, steady_clock
/// elsewhere): only ratios of its readings on one machine mean anything.
inline std::uint64_t ticks() {
#if defined(__x86_64__) || defined(__i386__)
  return __builtin_ia32_rdtsc();
#else
  return std::uint64_t(std::chrono::steady_clock::now().time_since_epoch().count());
#endif
}

/// How a team splits n items (discs, pair-list entries) into contiguous blocks, thread u the
/// u-th: by shares that follow the threads' measured speeds, so that a thread on a slower or
/// busier CPU, or one whose block costs more (its stores met in another core's cache), gets
/// less. Each thread notes its block's time every step (`note`); one thread, while the others
/// wait, moves the shares every `window` notes (`update`): toward the split that would have
/// given every thread the same time at the median of its window's times (a step that the
/// machine stalled does not count), by half the way and at most `max_move` per update. The
/// split never changes what is computed, only which thread computes it: the driver's passes
/// give the same results for any split (Simulation::set_threads). Copies are independent.
class Balance {
 public:
  static constexpr std::size_t window = 32;
  static constexpr double max_move = 0.02;

  /// Equal shares for a team of `team` (and adapting).
  void reset(std::size_t team) {
    shares_.assign(team, 1.0 / double(team));
    slots_.assign(team, Slot{});
    speed_.assign(team, 0.0);
    adapt_ = true;
  }
  std::size_t team() const { return shares_.size(); }
  const std::vector<double>& shares() const { return shares_; }
  /// Fixed shares (normalised), no adapting while `adapt` is false.
  void set_shares(std::vector<double> shares, bool adapt) {
    double sum = 0.0;
    for (const double x : shares) sum += x;
    for (double& x : shares) x /= sum;
    shares_ = std::move(shares);
    slots_.assign(shares_.size(), Slot{});
    speed_.assign(shares_.size(), 0.0);
    adapt_ = adapt;
  }

  /// The start of thread u's block of [0, n) in a team of `team` (u = team: n), a multiple
  /// of `align`; an equal split for a team of another size than the shares'.
  std::size_t start(std::size_t u, std::size_t team, std::size_t n, std::size_t align) const {
    if (u >= team) return n;
    double before = double(u) / double(team);
    if (team == shares_.size()) {
      before = 0.0;
      for (std::size_t k = 0; k < u; ++k) before += shares_[k];
    }
    return std::min(n, std::size_t(before * double(n)) / align * align);
  }

  /// Thread t's time for its block in one step (by thread t only, on its own cache line).
  void note(std::size_t t, std::uint64_t time) {
    if (t >= slots_.size()) return;
    Slot& s = slots_[t];
    s.times[s.count % window] = time;
    ++s.count;
  }

  /// By one thread while the rest of the team waits (Barrier::wait's `last`).
  void update() {
    const std::size_t team = shares_.size();
    if (!adapt_ || team < 2) return;
    for (const Slot& s : slots_)
      if (s.count < window) return;
    std::vector<double>& speed = speed_;  // (shares per tick; sized with the shares)
    double total = 0.0;
    for (std::size_t u = 0; u < team; ++u) {
      std::array<std::uint64_t, window> t = slots_[u].times;
      std::nth_element(t.begin(), t.begin() + window / 2, t.end());
      speed[u] = shares_[u] / double(std::max<std::uint64_t>(t[window / 2], 1));
      total += speed[u];
      slots_[u].count = 0;
    }
    double sum = 0.0;
    for (std::size_t u = 0; u < team; ++u) {
      const double move = std::clamp(0.5 * (speed[u] / total - shares_[u]), -max_move, max_move);
      shares_[u] = std::max(shares_[u] + move, 0.25 / double(team));
      sum += shares_[u];
    }
    for (double& x : shares_) x /= sum;
  }

 private:
  struct alignas(64) Slot {
    std::array<std::uint64_t, window> times{};
    std::size_t count = 0;
  };
  std::vector<double> shares_ = std::vector<double>(1, 1.0);
  std::vector<Slot> slots_ = std::vector<Slot>(1);
  std::vector<double> speed_ = std::vector<double>(1);  ///< update's work space (no allocation)
  bool adapt_ = true;
};

}  // namespace gdem::parallel
