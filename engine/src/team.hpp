// The engine's thread teams: OpenMP only when more than one thread works. A region of one
// thread (num_threads(1), or a false if clause) still ends in libgomp's team barrier, whose
// futex wake is a system call: three of them a step took 20 % of a 300-disk drum's time.
#pragma once

#include <omp.h>

namespace granular::engine {

/// Most threads a team of per-thread partial results is sized for (/threads is at most 64).
inline constexpr int kMaxTeam = 64;

/// Calls f(t, nt) on each of T threads (t = 0..nt-1), or f(0, 1) inline when T <= 1.
template <class F>
void on_team(int T, F&& f) {
  if (T <= 1) {
    f(0, 1);
    return;
  }
#pragma omp parallel num_threads(T)
  f(omp_get_thread_num(), omp_get_num_threads());
}

/// The team barrier inside on_team's f; nothing on a team of one.
inline void team_barrier(int nt) {
  if (nt > 1) {
#pragma omp barrier
  }
}

}  // namespace granular::engine
