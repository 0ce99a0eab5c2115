#pragma once
// OpenMP queries that also compile without OpenMP (RHEODEM_OPENMP=OFF: one thread).
#ifdef _OPENMP
#include <omp.h>
#endif

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>
#if defined(__linux__)
#include <sched.h>
#endif

namespace rheodem {

// The CPUs this process may run on (its affinity mask: what mpirun's binding, taskset or a SLURM
// task allows); empty where the system does not say.
inline std::vector<int> allowed_cpus() {
  std::vector<int> cpus;
#if defined(__linux__)
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof(set), &set) != 0) return cpus;
  for (int c = 0; c < CPU_SETSIZE; ++c)
    if (CPU_ISSET(c, &set)) cpus.push_back(c);
#endif
  return cpus;
}

inline int omp_threads() {
#ifdef _OPENMP
  return omp_get_max_threads();
#else
  return 1;
#endif
}
// The threads of the parallel regions this thread starts from now on.
inline void set_omp_threads([[maybe_unused]] int n) {
#ifdef _OPENMP
  omp_set_num_threads(n);
#endif
}
// Inside a parallel region: this thread's number and the team's size.
inline int omp_thread_id() {
#ifdef _OPENMP
  return omp_get_thread_num();
#else
  return 0;
#endif
}
inline int omp_team_size() {
#ifdef _OPENMP
  return omp_get_num_threads();
#else
  return 1;
#endif
}

// Ranges of the thread split start at multiples of this many particles: whole cache lines of
// every per-particle array of doubles or Vec3s, and whole blocks of the contact-sum reduction
// (ContactSums::kBlock), which therefore adds up alike for any number of threads.
inline constexpr std::size_t kThreadGrain = 64;

// The even split of n iterations into contiguous ranges, one per thread in thread order, of
// ceil(n / n_threads) iterations each rounded up to a multiple of kThreadGrain: thread t's range
// [first, second) (the last threads' may be short or empty).
inline std::pair<std::size_t, std::size_t> even_range(std::size_t n, int t, int n_threads) {
  const std::size_t even = (n + n_threads - 1) / n_threads;
  const std::size_t size = (even + kThreadGrain - 1) / kThreadGrain * kThreadGrain;
  return {std::min(n, size * t), std::min(n, size * (t + 1))};
}

// The split of the owned particles that the threads' loops use while a pair list lasts, set at
// each build by the pair loop's balance (ThreadChunks::balance) for the n owned particles and
// the team then: bounds[t] .. bounds[t + 1] is thread t's range, every bound but the last a
// multiple of kThreadGrain. Results do not depend on where the bounds lie (the contact sums add
// up per block of kThreadGrain, contributions in pair order), only the threads' waits do.
// One per process, as the team is: several simulations in a process share it, which costs them
// balance at most, never results.
struct OwnedSplit {
  std::size_t n = 0;
  int n_threads = 0;
  std::vector<std::size_t> bounds;
  // Cumulative fractions of the particles (0, ..., 1) to use instead of the balance's, for a
  // team of pinned.size() - 1 threads: tests that need a given split set it.
  std::vector<double> pinned;
};
inline OwnedSplit the_owned_split;  // a variable, not a function's static: no guard to test at each use
inline OwnedSplit& owned_split() { return the_owned_split; }

// Thread t's range of n iterations in a team of n_threads: the owned split's where it was set
// for n and this team, else even_range. The loops whose threads must agree on who writes what
// (the integrator, the pair-loop chunks, the force return, the line claims) all take their
// ranges from here rather than from an OpenMP schedule(static), whose split of the remainder
// differs between implementations.
inline std::pair<std::size_t, std::size_t> static_range(std::size_t n, int t, int n_threads) {
  const OwnedSplit& split = owned_split();
  if (n == split.n && n_threads == split.n_threads) return {split.bounds[t], split.bounds[t + 1]};
  return even_range(n, t, n_threads);
}

// Which thread writes each ghost (0-based among the ghosts): planned with the pair list for a
// team size (ThreadChunks); for any other team, or without a plan, the static split.
struct GhostWriters {
  int n_threads = 0;
  std::vector<std::uint16_t> thread;  // per ghost

  bool writes(std::size_t g, std::size_t n_ghosts, int me, int team) const {
    if (team == 1) return true;  // (called per ghost: the one-thread case without a split's tests)
    if (team == n_threads && thread.size() == n_ghosts) return thread[g] == me;
    const auto [g0, g1] = static_range(n_ghosts, me, team);
    return g >= g0 && g < g1;
  }
};

// Takes this thread's ownership of the cache lines of elements [first, last) before a loop
// rewrites them, when another thread has read them since (the chunk boundaries of the pair
// loop, the sources of ghosts). A line another core has read is shared; the first store to it
// must wait for the other copy to be invalidated. Inside a loop with arithmetic per store this
// costs ~14 ns per line on the 2-core development VM, in this loop of bare stores ~7 ns
// (bench/cache_line_claims); but claiming lines that are already this core's costs too, so only
// loops that rewrite what other threads read claim. Writes back one byte of each line with the
// value it has, from an element this thread owns: no other thread writes those bytes.
template <class T>
inline void claim_for_writing(T* first, T* last) {
  std::uintptr_t line = ~std::uintptr_t{0};
  for (T* e = first; e < last; ++e) {
    const std::uintptr_t at = reinterpret_cast<std::uintptr_t>(e) / 64;
    if (at == line) continue;
    line = at;
    volatile unsigned char* byte = reinterpret_cast<volatile unsigned char*>(e);
    *byte = *byte;
  }
}

// Inside a parallel region: this thread's static_range of [0, n).
inline std::pair<std::size_t, std::size_t> this_thread_range(std::size_t n) {
  return static_range(n, omp_thread_id(), omp_team_size());
}

// Inside a parallel region, with more than one thread: claim_for_writing of this thread's
// elements [first, last) of each of `arrays`.
template <class... Arrays>
inline void claim_range([[maybe_unused]] std::size_t first, [[maybe_unused]] std::size_t last, Arrays&... arrays) {
  if (omp_team_size() == 1) return;
  (claim_for_writing(arrays.data() + first, arrays.data() + last), ...);
}

// body(i) for every i in [0, n), on a new team: each thread over its this_thread_range, after
// claiming its elements of `rewritten` (the arrays body writes that other threads may have
// read since). The one loop shape of the integrator, so that its passes all split alike.
template <class Body, class... Arrays>
inline void for_each_in_thread_ranges(std::size_t n, const Body& body, Arrays&... rewritten) {
#pragma omp parallel
  {
    const auto [first, last] = this_thread_range(n);
    claim_range(first, last, rewritten...);
    for (std::size_t i = first; i < last; ++i) body(i);
  }
}

// As for_each_in_thread_ranges, a block of at most kThreadGrain iterations at a time:
// block(first, last) for each whole block of this thread's range, in order. Thread ranges are
// whole blocks, so block b is [b kThreadGrain, ...) for any number of threads: sums made per
// block and added in block order are bitwise the same for any team.
template <class Block, class... Arrays>
inline void for_each_block_in_thread_ranges(std::size_t n, const Block& block, Arrays&... rewritten) {
#pragma omp parallel
  {
    const auto [first, last] = this_thread_range(n);
    claim_range(first, last, rewritten...);
    for (std::size_t b = first; b < last; b += kThreadGrain) block(b, std::min(last, b + kThreadGrain));
  }
}

}  // namespace rheodem
