#pragma once
// OpenMP queries that also compile without OpenMP (RHEODEM_OPENMP=OFF: one thread).
#ifdef _OPENMP
#include <omp.h>
#endif

#include <algorithm>
#include <cstddef>
#include <utility>

namespace rheodem {

inline int omp_threads() {
#ifdef _OPENMP
  return omp_get_max_threads();
#else
  return 1;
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

// The iterations [first, second) that thread t of a team of n_threads gets from an OpenMP loop
// over n iterations with schedule(static) and no chunk size: equal contiguous ranges (OpenMP
// 5.2, 11.5.3), of ceil(n / n_threads) iterations, in thread order.
inline std::pair<std::size_t, std::size_t> static_range(std::size_t n, int t, int n_threads) {
  const std::size_t size = (n + n_threads - 1) / n_threads;
  return {std::min(n, size * t), std::min(n, size * (t + 1))};
}

}  // namespace rheodem
