// Neighbour-search and force cost per particle against polydispersity w = r_max / r_min.
// Dense periodic packings (phi = 0.6, mean d = 1, diameters uniform in [d_min, w d_min]) are
// made by random insertion at phi = 0.30 and inflating the radii. Reports, per w, the median
// of several repetitions: list build time per particle, pairs per particle, and the force
// kernel time per particle. A cell size set by the largest particle must not make w = 3
// quadratic: the per-pair cut-off r_i + r_j + skin keeps the list at the real neighbours.
//   usage: bench_neighbor_cost [N=32768] [repetitions=5]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "cases/packing.hpp"
#include "engine/simulation.hpp"

using namespace rheodem;

namespace {

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

Simulation dense(double w, long n) {
  const double d_min = 2.0 / (1.0 + w);
  Packing gas = random_packing(n, d_min, w * d_min, 1.0, 0.30, 17);
  const double grow = std::cbrt(0.60 / 0.30);
  Particles p;
  for (std::size_t i = 0; i < gas.particles.n_owned; ++i)
    p.add(gas.particles.id[i], grow * gas.particles.radius[i], 1.0, gas.particles.x[i]);
  ContactParams cp;
  cp.normal.k1 = cp.normal.k2max = 1e5;
  cp.normal.gamma = 20;
  cp.damping = DampingMode::mass_scaled;
  cp.tangential = {28600, 5.7, 0.01, 0.01};
  return Simulation(std::move(p), PeriodicCell(gas.box, {true, true, true}), cp, 1e-4, 0.1);
}

}  // namespace

int main(int argc, char** argv) {
  const long n = argc > 1 ? std::atol(argv[1]) : 32768;
  const int reps = argc > 2 ? std::atoi(argv[2]) : 5;
  using clock = std::chrono::steady_clock;
  std::printf("w    N      pairs/particle  build_us/particle  force_ns/particle  force_ns/pair\n");
  for (double w : {1.0, 2.0, 3.0}) {
    Simulation sim = dense(w, n);
    sim.initialise();
    std::vector<double> build, force;
    for (int r = 0; r < reps; ++r) {
      auto t0 = clock::now();
      sim.rebuild_for_benchmark();
      auto t1 = clock::now();
      for (int s = 0; s < 20; ++s) sim.forces_for_benchmark();
      auto t2 = clock::now();
      build.push_back(std::chrono::duration<double>(t1 - t0).count() / n);
      force.push_back(std::chrono::duration<double>(t2 - t1).count() / 20 / n);
    }
    const double pairs = double(sim.neighbors().n_pairs()) / n;
    std::printf("%.0f  %6ld  %14.2f  %17.3f  %17.1f  %13.2f\n", w, n, pairs, median(build) * 1e6,
                median(force) * 1e9, median(force) * 1e9 / pairs);
  }
}
