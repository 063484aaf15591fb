// The engine's thread teams: OpenMP only when more than one thread works. A region of one
// thread (num_threads(1), or a false if clause) still ends in libgomp's team barrier, whose
// futex wake is a system call: three of them a step took 20 % of a 300-disk drum's time.
#pragma once

#include <omp.h>

#include <array>
#include <atomic>
#include <thread>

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

/// One flag per thread of a team, for a wait on some threads only: set(t) publishes what
/// thread t wrote before it (release), wait_below(t) returns once threads 0..t-1 have set
/// theirs (acquire). Fresh (all clear) per use; shared by reference inside on_team's f.
class TeamFlags {
 public:
  void set(int t) { f_[static_cast<std::size_t>(t)].store(true, std::memory_order_release); }
  void wait_below(int t) const {
    for (int v = 0; v < t; ++v)
      // Spin a while (the other thread is normally microseconds away), then give the core up:
      // on a loaded machine the thread awaited may be the one waiting for it.
      for (int spins = 0; !f_[static_cast<std::size_t>(v)].load(std::memory_order_acquire); ++spins)
        if (spins >= 4096) std::this_thread::yield();
#if defined(__x86_64__) || defined(__i386__)
        else __builtin_ia32_pause();
#endif
  }

 private:
  std::array<std::atomic<bool>, kMaxTeam> f_{};
};

}  // namespace granular::engine
