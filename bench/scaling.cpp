// Cost per particle-step and memory per particle against system size on one rank.
// The SS4096 start (bench/data/ss4096_start.txt: a sheared, steady Lees-Edwards packing of
// 4096 polydisperse spheres) tiled n x n x n times, so every size runs the same local flow:
// the same density, contact network, velocity fluctuations and shear rate (the copies' x
// velocities follow the streaming profile gamma_dot y of the larger box). SS4096 contact
// parameters, time step and skin. Prints one line:
//   N=... steps=... loop_s=... ns_per_particle_step=... rss_MB=... bytes_per_particle=... steps_per_rebuild=... warmup_steps=... huge_pages=...
// Memory is the peak resident set of the process (getrusage), so the per-particle figure
// includes fixed costs; compare sizes to see the part that grows with N.
// With `partners` it then prints where the listed pairs' partners lie in memory: the share that
// are ghosts and, for owned partners (always earlier in memory than their owner), how far
// back, in particles. Partners far back are the ones whose records and force lines have left the
// cache since the sweep last touched them.
//   usage: bench_scaling COPIES_PER_AXIS [steps=300] [start_file] [partners]   (N = 4096 COPIES^3)
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "bench/tiled_start.hpp"
#include "cases/packing.hpp"
#include "core/huge_pages.hpp"
#include "engine/simulation.hpp"

using namespace rheodem;

namespace {

// Shares of the listed pairs by where the partner lies: a ghost, or an owned particle so many
// particles before its owner.
void print_partner_distances(const NeighborList& nl) {
  const std::size_t n_owned = nl.n_owned();
  constexpr long edges[] = {256, 2048, 16384, 65536, 131072};
  constexpr int n_edges = sizeof(edges) / sizeof(edges[0]);
  long within[n_edges + 1] = {}, ghosts = 0, after = 0, pairs = 0;
  for (std::size_t i = 0; i < n_owned; ++i)
    for (std::uint32_t k = nl.first(i); k < nl.first(i + 1); ++k, ++pairs) {
      const std::size_t j = nl.partner(k);
      if (j >= n_owned) ++ghosts;
      else if (j > i) ++after;
      else ++within[std::upper_bound(edges, edges + n_edges, static_cast<long>(i - j)) - edges];
    }
  auto share = [pairs](long count) { return 100.0 * static_cast<double>(count) / static_cast<double>(std::max(1L, pairs)); };
  std::printf("listed_pairs=%ld ghost_partner_pct=%.2f later_partner_pct=%.2f back_pct:", pairs, share(ghosts), share(after));
  for (int b = 0; b <= n_edges; ++b) {
    if (b < n_edges) std::printf(" <%ld=%.2f", edges[b], share(within[b]));
    else std::printf(" more=%.2f", share(within[b]));
  }
  std::printf("\n");
}

}  // namespace

int main(int argc, char** argv) {
  reexec_with_huge_pages(argv);  // as rheodem does (RHEODEM_HUGE_PAGES=0: 4 KiB pages)
  keep_freed_memory();
  const int copies = argc > 1 ? std::atoi(argv[1]) : 1;
  const long steps = argc > 2 ? std::atol(argv[2]) : 300;
  const std::string file = argc > 3 ? argv[3] : "bench/data/ss4096_start.txt";
  const Packing start = read_start_file(file, 1.0);
  Particles p = bench::tiled(start, copies);
  const long n = static_cast<long>(p.n_owned);
  Simulation sim(std::move(p), bench::sheared_cell(start, copies), bench::ss4096_contact(), bench::kTimeStep,
                 bench::kSkin);
  sim.set_streaming_profile(bench::kShearRate);
  // Warm-up through two pair-list rebuilds after the first: the first rebuilds grow the pair
  // arrays and the history stores to their working sizes (at 262144 particles that faults in
  // and zeroes ~250 MB once, 0.7 s, 7 % of a 300-step loop), a cost a run pays once, not per step.
  sim.run(20);
  const std::size_t rebuilds_at_start = sim.neighbors().n_rebuilds();
  long warmup = 20;
  while (sim.neighbors().n_rebuilds() < rebuilds_at_start + 2 && warmup < 2000) {
    sim.run(10);
    warmup += 10;
  }
  const std::size_t rebuilds_before = sim.neighbors().n_rebuilds();
  const auto t0 = std::chrono::steady_clock::now();
  sim.run(steps);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  const double rss = ru.ru_maxrss * 1024.0;
  std::printf("N=%ld steps=%ld loop_s=%.3f ns_per_particle_step=%.1f rss_MB=%.1f bytes_per_particle=%.0f "
              "pairs_per_particle=%.2f steps_per_rebuild=%.1f warmup_steps=%ld huge_pages=%s\n",
              n, steps, secs, secs / steps / n * 1e9, rss / 1e6, rss / n, double(sim.neighbors().n_pairs()) / n,
              double(steps) / std::max<std::size_t>(1, sim.neighbors().n_rebuilds() - rebuilds_before), warmup,
              huge_pages_state().c_str());
  if (argc > 4 && std::string(argv[4]) == "partners") print_partner_distances(sim.neighbors());
}
