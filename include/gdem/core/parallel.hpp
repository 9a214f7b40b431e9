// Work sharing for OpenMP builds (-fopenmp): a Simulation with set_threads(n > 1) runs each
// step in a team of threads, and the steppers' per-disc loops split over the team. Without
// OpenMP the pragmas vanish and a team is the calling thread alone.
#pragma once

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

}  // namespace gdem::parallel
