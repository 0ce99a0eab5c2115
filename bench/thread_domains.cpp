// One rank's threads two ways, on the same tiled SS4096 flow (bench/tiled_start.hpp):
//   openmp T: one Simulation whose loops split over an OpenMP team of T threads (what
//             `rheodem run` does with OMP_NUM_THREADS=T): bitwise the one-thread trajectory;
//   team T:   T Simulations, one per thread, each on its own sub-box with its own arrays, the
//             threads working like ranks (parallel/thread_team.hpp): the trajectory of T ranks.
// Prints one line:
//   mode=... threads=... N=... steps=... loop_s=... mps=... pressure=... tau=...
// (mps: million particle-steps per second; pressure and tau after the last step, whole box).
//   usage: bench_thread_domains openmp|team THREADS [steps=6000] [copies=1] [start_file]
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "bench/tiled_start.hpp"
#include "core/huge_pages.hpp"
#include "core/threads.hpp"
#include "engine/simulation.hpp"
#include "parallel/thread_team.hpp"

using namespace rheodem;

namespace {

struct Result {
  double seconds = 0;
  Measurement m;
};

Simulation make(const Packing& start, int copies, Domain domain) {
  Simulation sim(bench::tiled(start, copies), bench::sheared_cell(start, copies), bench::ss4096_contact(),
                 bench::kTimeStep, bench::kSkin, std::move(domain));
  sim.set_streaming_profile(bench::kShearRate);
  return sim;
}

// Warm-up (first rebuild, first touch), then the timed steps.
double timed_run(Simulation& sim, long steps, ThreadTeam* team, int me) {
  sim.run(20);
  if (team) team->barrier(me);
  const auto t0 = std::chrono::steady_clock::now();
  sim.run(steps);
  if (team) team->barrier(me);
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

Result openmp(const Packing& start, int copies, int threads, long steps) {
  set_omp_threads(threads);
  Simulation sim = make(start, copies, Domain{});
  Result r;
  r.seconds = timed_run(sim, steps, nullptr, 0);
  r.m = sim.measure_stress();
  return r;
}

Result team(const Packing& start, int copies, int threads, long steps) {
  auto team = std::make_shared<ThreadTeam>(threads);
  Result r;
  team->run([&](int me) {
    set_omp_threads(1);  // each member is one thread, as a rank is
    Simulation sim = make(start, copies, Domain(team, me, {0, 0, 0}));
    const double seconds = timed_run(sim, steps, team.get(), me);
    const Measurement m = sim.measure_stress();  // collective
    if (me == 0) r = {seconds, m};
  });
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  reexec_with_huge_pages(argv);
  keep_freed_memory();
  if (argc < 3 || (std::strcmp(argv[1], "openmp") != 0 && std::strcmp(argv[1], "team") != 0)) {
    std::fprintf(stderr, "usage: bench_thread_domains openmp|team THREADS [steps=6000] [copies=1] [start_file]\n");
    return 2;
  }
  const bool as_team = std::strcmp(argv[1], "team") == 0;
  const int threads = std::atoi(argv[2]);
  const long steps = argc > 3 ? std::atol(argv[3]) : 6000;
  const int copies = argc > 4 ? std::atoi(argv[4]) : 1;
  const std::string file = argc > 5 ? argv[5] : "bench/data/ss4096_start.txt";
  if (threads < 1 || steps < 1 || copies < 1) {
    std::fprintf(stderr, "bench_thread_domains: THREADS, steps and copies must be >= 1\n");
    return 2;
  }
  const Packing start = read_start_file(file, 1.0);
  const Result r = as_team ? team(start, copies, threads, steps) : openmp(start, copies, threads, steps);
  const double n = static_cast<double>(start.particles.n_owned) * copies * copies * copies;
  std::printf("mode=%s threads=%d N=%.0f steps=%ld loop_s=%.4f mps=%.3f pressure=%.9g tau=%.9g\n", argv[1], threads, n,
              steps, r.seconds, n * steps / r.seconds / 1e6, r.m.pressure, r.m.tau);
}
