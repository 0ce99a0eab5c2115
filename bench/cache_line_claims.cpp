// What a store to a cache line that another core has just read costs, and what claiming the
// lines first (core/threads.hpp, claim_for_writing) saves. Two threads each own half of the
// particle arrays of an integrator-like loop (v += h f / m, w += h t / I, x += dt v). Between
// passes, each thread reads a fraction of the other half (as the pair loop reads the particles
// across a chunk boundary). Prints the loop's time per pass for each fraction, without and with
// a claim pass before the loop, and the extra time per line read by the other core.
// The default size, 5166, is SS4096's owned particles plus ghosts; sizes whose arrays are a
// multiple of 4 KiB (4096 Vec3) add 4K-aliasing stalls to every store (see bench/thread_layout.cpp).
//   usage: OMP_NUM_THREADS=2 build/bench_cache_line_claims [PARTICLES=5166] [PASSES=5000]
#include <omp.h>

#include <cstdio>
#include <cstdlib>
#include <vector>

#include "core/threads.hpp"
#include "core/vec3.hpp"

using rheodem::Vec3;

namespace {

struct Arrays {
  std::vector<Vec3> x, v, w, f, t;
  std::vector<double> inv_mass, inv_inertia;
  explicit Arrays(std::size_t n)
      : x(n, {1, 2, 3}), v(n), w(n), f(n, {1, 1, 1}), t(n, {1, 1, 1}), inv_mass(n, 1.0), inv_inertia(n, 1.0) {}
};

// Seconds per pass of the loop on thread 0, with `shared` of each half read by the other thread.
double seconds_per_pass(Arrays& a, double shared, bool claim, int passes) {
  const std::size_t n = a.x.size();
  double total = 0, sink = 0;
#pragma omp parallel reduction(+ : sink)
  {
    const int me = omp_get_thread_num(), team = omp_get_num_threads();
    const auto [i0, i1] = rheodem::static_range(n, me, team);
    const auto [o0, o1] = rheodem::static_range(n, (me + 1) % team, team);
    const std::size_t o_end = o0 + static_cast<std::size_t>(shared * static_cast<double>(o1 - o0));
    for (int pass = 0; pass < passes; ++pass) {
      const double start = omp_get_wtime();
      if (claim) rheodem::claim_range(i0, i1, a.x, a.v, a.w);
      for (std::size_t i = i0; i < i1; ++i) {
        a.v[i] += (1e-9 * a.inv_mass[i]) * a.f[i];
        a.w[i] += (1e-9 * a.inv_inertia[i]) * a.t[i];
        a.x[i] += 1e-9 * a.v[i];
      }
#pragma omp barrier
      if (me == 0) total += omp_get_wtime() - start;
      if (team > 1)
        for (std::size_t j = o0; j < o_end; ++j) sink += a.x[j].x + a.v[j].y + a.w[j].z;
#pragma omp barrier
    }
  }
  if (sink == 42) std::printf(" ");  // keeps the reads
  return total / passes;
}

}  // namespace

int main(int argc, char** argv) {
  const std::size_t n = argc > 1 ? std::strtoul(argv[1], nullptr, 10) : 5166;
  const int passes = argc > 2 ? std::atoi(argv[2]) : 5000;
  Arrays a(n);
  const double lines_per_particle = 3.0 * sizeof(Vec3) / 64.0;  // x, v and w
  std::printf("threads=%d particles=%zu passes=%d\n", omp_get_max_threads(), n, passes);
  const double plain0 = seconds_per_pass(a, 0.0, false, passes), claimed0 = seconds_per_pass(a, 0.0, true, passes);
  for (double shared : {0.0, 0.1, 0.25, 0.5, 1.0}) {
    const double plain = seconds_per_pass(a, shared, false, passes);
    const double claimed = seconds_per_pass(a, shared, true, passes);
    const double lines = shared * static_cast<double>(n / 2) * lines_per_particle;
    std::printf("read by the other core %4.0f %%: loop %7.2f us, claimed first %7.2f us", 100 * shared, plain * 1e6,
                claimed * 1e6);
    if (lines > 0)
      std::printf("  (extra per line read: %5.1f ns, claimed %5.1f ns)", (plain - plain0) / lines * 1e9,
                  (claimed - claimed0) / lines * 1e9);
    std::printf("\n");
  }
}
