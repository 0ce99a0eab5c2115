#pragma once
// OpenMP queries that also compile without OpenMP (RHEODEM_OPENMP=OFF: one thread).
#ifdef _OPENMP
#include <omp.h>
#endif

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

}  // namespace rheodem
