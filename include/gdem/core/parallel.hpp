// Work sharing for OpenMP builds (-fopenmp): a Simulation with set_threads(n > 1) runs each
// step in a team of threads, and the steppers' per-disc loops split over the team. Without
// OpenMP the pragmas vanish and a team is the calling thread alone.
#pragma once

#include <atomic>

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
/// The same without the closing barrier (the steppers' passes): only where what follows, until
/// the next barrier, reads of what this loop writes only the entries of its own thread's discs
/// (static blocks of loops over the same discs go to the same threads).
#define GDEM_FOR_EACH_DISC_NOWAIT GDEM_PRAGMA(omp for schedule(static) nowait)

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
    const auto team = unsigned(team_size());
    if (team <= 1) return;
    // (the generation cannot move on before this thread arrives)
    const unsigned generation = generation_.load(std::memory_order_acquire);
    if (arrived_.fetch_add(1, std::memory_order_acq_rel) + 1 == team) {
      arrived_.store(0, std::memory_order_relaxed);  // (before the release below)
      generation_.store(generation + 1, std::memory_order_release);
      generation_.notify_all();
      return;
    }
    for (unsigned spins = 0; generation_.load(std::memory_order_acquire) == generation; ++spins) {
      if (spins < spin_limit) {
#if defined(__x86_64__) || defined(__i386__)
        __builtin_ia32_pause();
#endif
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

}  // namespace gdem::parallel
