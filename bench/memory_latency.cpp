// What one core's memory costs, to read the cost-against-size table (docs/performance.md) by:
// the latency of a dependent load (a random cyclic chase through one line per 64 bytes) for
// working sets from 1 MB to 512 MB, where it steps up past each cache level, and the bandwidth
// of a streaming read-modify-write pass over a working set (counted as bytes read plus written).
//   usage: build/bench_memory_latency [LARGEST_MB=512]
// Prints one line per size; the best of 3 repetitions.
#include <sys/mman.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <numeric>
#include <random>
#include <vector>

namespace {

using Clock = std::chrono::steady_clock;

double seconds(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// Lines of 64 bytes, the first word of each the index of the next line in a random cycle.
struct Lines {
  std::size_t n;
  std::uint64_t* data;
  explicit Lines(std::size_t bytes) : n(bytes / 64) {
    data = static_cast<std::uint64_t*>(std::aligned_alloc(2u << 20, n * 64));
    madvise(data, n * 64, MADV_HUGEPAGE);  // as rheodem's arrays (core/huge_pages.hpp): no TLB walks
  }
  ~Lines() { std::free(data); }
  Lines(const Lines&) = delete;
  Lines& operator=(const Lines&) = delete;
};

double chase_ns(std::size_t bytes) {
  Lines lines(bytes);
  std::vector<std::size_t> order(lines.n);
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::shuffle(order.begin(), order.end(), std::mt19937_64(1));
  for (std::size_t k = 0; k < lines.n; ++k) lines.data[8 * order[k]] = 8 * order[(k + 1) % lines.n];
  const long loads = 10000000;
  double best = 1e30;
  volatile std::uint64_t sink = 0;
  for (int rep = 0; rep < 3; ++rep) {
    std::uint64_t at = 0;
    const auto t0 = Clock::now();
    for (long s = 0; s < loads; ++s) at = lines.data[at];
    best = std::min(best, seconds(t0));
    sink = sink + at;
  }
  return best / loads * 1e9;
}

double stream_gb_per_s(std::size_t bytes) {
  const std::size_t n = bytes / sizeof(double);
  double* a = static_cast<double*>(std::aligned_alloc(2u << 20, n * sizeof(double)));
  madvise(a, n * sizeof(double), MADV_HUGEPAGE);
  for (std::size_t i = 0; i < n; ++i) a[i] = static_cast<double>(i);
  double best = 1e30;
  for (int rep = 0; rep < 3; ++rep) {
    const auto t0 = Clock::now();
    for (std::size_t i = 0; i < n; ++i) a[i] = a[i] * 1.0000001;
    best = std::min(best, seconds(t0));
  }
  std::free(a);
  return 2.0 * bytes / best / 1e9;
}

}  // namespace

int main(int argc, char** argv) {
  const long largest = argc > 1 ? std::atol(argv[1]) : 512;
  for (long mb = 1; mb <= largest; mb *= 2) {
    const std::size_t bytes = static_cast<std::size_t>(mb) << 20;
    std::printf("working_set_MB=%ld dependent_load_ns=%.1f stream_rw_GB_per_s=%.1f\n", mb, chase_ns(bytes),
                stream_gb_per_s(bytes));
  }
}
