// Round trip of one cache line between two cores: thread A writes a counter, thread B waits
// for it and answers, A waits for the answer. On the 2-vCPU development VM this flips between
// about 90 ns and about 340 ns round trip within the hour (the two vCPUs placed on cores that
// share a level-3 cache, or not), and the threaded step follows it: every line that one thread
// writes and another reads costs half of this. bench/ss_parallel prints it in every round, so
// that each threaded result comes labelled with the state it ran in.
//   usage: build/bench_core_to_core [ROUND_TRIPS=200000] [CPU_A=0] [CPU_B=1]
// Prints the median of 5 repetitions, in ns per round trip.
#include <pthread.h>
#include <sched.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <thread>
#include <vector>

namespace {

void pin_to(int cpu) {
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  pthread_setaffinity_np(pthread_self(), sizeof set, &set);
}

double round_trip_ns(long trips, int cpu_a, int cpu_b) {
  alignas(64) std::atomic<long> line{0};
  std::thread answer([&] {
    pin_to(cpu_b);
    for (long i = 0; i < trips; ++i) {
      while (line.load(std::memory_order_acquire) != 2 * i + 1) {}
      line.store(2 * i + 2, std::memory_order_release);
    }
  });
  pin_to(cpu_a);
  const auto t0 = std::chrono::steady_clock::now();
  for (long i = 0; i < trips; ++i) {
    line.store(2 * i + 1, std::memory_order_release);
    while (line.load(std::memory_order_acquire) != 2 * i + 2) {}
  }
  const auto t1 = std::chrono::steady_clock::now();
  answer.join();
  return std::chrono::duration<double, std::nano>(t1 - t0).count() / trips;
}

}  // namespace

int main(int argc, char** argv) {
  const long trips = argc > 1 ? std::atol(argv[1]) : 200000;
  const int cpu_a = argc > 2 ? std::atoi(argv[2]) : 0, cpu_b = argc > 3 ? std::atoi(argv[3]) : 1;
  if (trips <= 0 || cpu_a < 0 || cpu_b < 0) {
    std::fprintf(stderr, "usage: bench_core_to_core [ROUND_TRIPS>0] [CPU_A>=0] [CPU_B>=0]\n");
    return 2;
  }
  std::vector<double> t;
  for (int r = 0; r < 5; ++r) t.push_back(round_trip_ns(trips, cpu_a, cpu_b));
  std::sort(t.begin(), t.end());
  std::printf("core_to_core cpus=%d,%d round_trip_ns=%.1f (%.1f..%.1f)\n", cpu_a, cpu_b, t[2], t[0], t[4]);
}
