// Cost per particle-step and memory per particle against system size on one rank.
// A dense (phi = 0.64) sheared Lees-Edwards packing of N polydisperse spheres (w = 2, SS4096
// contact parameters) is run for a fixed number of steps; prints one line:
//   N=... steps=... loop_s=... ns_per_particle_step=... rss_MB=... bytes_per_particle=...
// Memory is the peak resident set of the process (getrusage), so the per-particle figure
// includes fixed costs; compare sizes to see the part that grows with N.
//   usage: bench_scaling N [steps=300]
#include <sys/resource.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <algorithm>
#include <numbers>

#include "cases/packing.hpp"
#include "core/simulation.hpp"

using namespace rheodem;

int main(int argc, char** argv) {
  const long n = argc > 1 ? std::atol(argv[1]) : 4096;
  const long steps = argc > 2 ? std::atol(argv[2]) : 300;
  Packing gas = random_packing(n, 2.0 / 3.0, 4.0 / 3.0, 1.0, 0.30, 11);
  const double grow = std::cbrt(0.64 / 0.30);
  const double rate = 0.316;
  Particles p;
  for (std::size_t i = 0; i < gas.particles.n_owned; ++i)
    p.add(gas.particles.id[i], grow * gas.particles.radius[i], 1.0, gas.particles.x[i],
          {rate * gas.particles.x[i].y, 0, 0});
  ContactParams cp;
  cp.damping = DampingMode::mass_scaled;
  cp.normal.k1 = cp.normal.k2max = 1e5;
  cp.normal.gamma = 85.628514;
  cp.tangential = {28600, 24.489755, 0.01, 0.01};
  PeriodicCell cell(gas.box, {true, true, true});
  cell.enable_lees_edwards(rate);
  Simulation sim(std::move(p), cell, cp, 1.0190811e-4, 0.1);
  sim.set_streaming_profile(rate);
  sim.run(50);  // let the first violent overlaps relax a little before timing
  const std::size_t rebuilds_before = sim.neighbors().n_rebuilds();
  const auto t0 = std::chrono::steady_clock::now();
  sim.run(steps);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  const double rss = ru.ru_maxrss * 1024.0;
  std::printf("N=%ld steps=%ld loop_s=%.3f ns_per_particle_step=%.1f rss_MB=%.1f bytes_per_particle=%.0f pairs_per_particle=%.2f steps_per_rebuild=%.1f\n",
              n, steps, secs, secs / steps / n * 1e9, rss / 1e6, rss / n, double(sim.neighbors().n_pairs()) / n,
              double(steps) / std::max<std::size_t>(1, sim.neighbors().n_rebuilds() - rebuilds_before));
}
