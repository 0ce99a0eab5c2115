// What one OpenMP parallel region and one barrier cost on this machine with the OpenMP runtime
// this build links (cmake/openmp_runtime.cmake): an empty region entered N times, then N
// barriers inside one region. The step enters several regions, so on a machine where these
// cost microseconds they are a visible share of a 4096-particle step (~130 us on two threads).
//   usage: OMP_NUM_THREADS=2 build/bench_omp_overhead [N=100000]
// Prints the median of 5 repetitions of each, in microseconds.
#include <omp.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <vector>

int main(int argc, char** argv) {
  const long n = argc > 1 ? std::atol(argv[1]) : 100000;
  if (n <= 0) {
    std::fprintf(stderr, "usage: bench_omp_overhead [N>0]\n");
    return 2;
  }
  std::vector<double> region, barrier;
  volatile int sink = 0;
  for (int r = 0; r < 5; ++r) {
    const double t0 = omp_get_wtime();
    for (long i = 0; i < n; ++i) {
#pragma omp parallel
      sink = omp_get_thread_num();
    }
    const double t1 = omp_get_wtime();
#pragma omp parallel
    for (long i = 0; i < n; ++i) {
#pragma omp barrier
    }
    const double t2 = omp_get_wtime();
    region.push_back((t1 - t0) / n * 1e6);
    barrier.push_back((t2 - t1) / n * 1e6);
  }
  std::sort(region.begin(), region.end());
  std::sort(barrier.begin(), barrier.end());
  std::printf("omp_overhead runtime=%s threads=%d region_us=%.2f (%.2f..%.2f) barrier_us=%.2f (%.2f..%.2f)\n",
              RHEODEM_OPENMP_RUNTIME_NAME, omp_get_max_threads(), region[2], region[0], region[4], barrier[2],
              barrier[0], barrier[4]);
  (void)sink;
}
