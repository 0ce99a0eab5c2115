// Where each thread's particles lie in memory, and what that costs a loop that reads nothing of
// the other thread's half. Two threads run an integrator-like pass (the final kick and first kick
// of the step: v = (v_half + dv) + dv, w likewise, x += dt v) over half of the particles each,
// with three layouts of the same data:
//   alone     one thread over one half of one set of arrays, the other thread idle (reference);
//   private   each thread its own arrays, allocated and first touched by itself;
//   halves    the two halves of one set of arrays: how rheodem's threads split the particles.
// Each thread's time inside its loop is measured (no barrier in it); printed: the median over
// the repetitions, which run interleaved across the layouts.
// The default size, 5166, is SS4096's owned particles plus ghosts. Avoid sizes whose arrays are
// a multiple of 4 KiB (e.g. 4096 Vec3): consecutive arrays then start at nearly the same address
// modulo 4 KiB, and the false store-to-load dependences that this causes (4K aliasing) slow every
// layout 2.4x on the development VM, hiding what this program measures.
//   usage: OMP_NUM_THREADS=2 build/bench_thread_layout [PARTICLES=5166] [PASSES=20000] [REPEATS=7]
#include <omp.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <vector>

#include "core/vec3.hpp"

using rheodem::Vec3;

namespace {

struct Arrays {
  std::vector<Vec3> x, v, w, f, t, v_half, w_half;
  std::vector<double> inv_mass, inv_inertia;
  explicit Arrays(std::size_t n)
      : x(n, {1, 2, 3}), v(n), w(n), f(n, {1, 1, 1}), t(n, {1, 1, 1}), v_half(n), w_half(n), inv_mass(n, 1.0),
        inv_inertia(n, 1.0) {}
};

// One pass over [i0, i1) of a; raw __restrict pointers, as in the integrator's compiled loop.
void pass(Arrays& a, std::size_t i0, std::size_t i1) {
  Vec3* __restrict x = a.x.data();
  Vec3* __restrict v = a.v.data();
  Vec3* __restrict w = a.w.data();
  const Vec3* __restrict f = a.f.data();
  const Vec3* __restrict t = a.t.data();
  const Vec3* __restrict vh = a.v_half.data();
  const Vec3* __restrict wh = a.w_half.data();
  const double* __restrict im = a.inv_mass.data();
  const double* __restrict ii = a.inv_inertia.data();
  const double h = 1e-9, dt = 1e-9;
  for (std::size_t i = i0; i < i1; ++i) {
    const Vec3 dv = (h * im[i]) * f[i], dw = (h * ii[i]) * t[i];
    v[i] = (vh[i] + dv) + dv;
    w[i] = (wh[i] + dw) + dw;
    x[i] += dt * v[i];
  }
}

enum class Layout { alone, private_arrays, halves };

// Microseconds per pass, per thread (thread 1: 0 when alone).
std::pair<double, double> time_layout(Layout layout, std::size_t n, int passes) {
  const std::size_t half = n / 2;
  Arrays shared(layout == Layout::private_arrays ? 0 : n);
  double busy[2][8] = {};  // a cache line each
#pragma omp parallel num_threads(2)
  {
    const int me = omp_get_thread_num();
    std::unique_ptr<Arrays> own;
    if (layout == Layout::private_arrays) own = std::make_unique<Arrays>(half);
    Arrays& a = own ? *own : shared;
    const std::size_t i0 = own ? 0 : me * half;
    const bool runs = layout != Layout::alone || me == 0;
#pragma omp barrier
    if (runs) {
      pass(a, i0, i0 + half);  // first touch and warm-up
      const double start = omp_get_wtime();
      for (int k = 0; k < passes; ++k) pass(a, i0, i0 + half);
      busy[me][0] = (omp_get_wtime() - start) / passes * 1e6;
    }
  }
  return {busy[0][0], busy[1][0]};
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  const std::size_t n = argc > 1 ? std::strtoul(argv[1], nullptr, 10) : 5166;
  const int passes = argc > 2 ? std::atoi(argv[2]) : 20000;
  const int repeats = argc > 3 ? std::atoi(argv[3]) : 7;
  std::printf("particles=%zu (half %zu per thread) passes=%d repeats=%d; microseconds per pass, medians\n", n, n / 2,
              passes, repeats);
  const std::pair<Layout, const char*> layouts[] = {
      {Layout::alone, "alone"}, {Layout::private_arrays, "private"}, {Layout::halves, "halves"}};
  constexpr int kLayouts = 3;
  // Repetitions interleaved across the layouts, so that a slow spell of the machine hits all.
  std::vector<std::vector<double>> t0(kLayouts), t1(kLayouts);
  for (int r = 0; r < repeats; ++r)
    for (int l = 0; l < kLayouts; ++l) {
      const auto [a, b] = time_layout(layouts[l].first, n, passes);
      t0[l].push_back(a);
      t1[l].push_back(b);
    }
  const double reference = median(t0[0]);
  for (int l = 0; l < kLayouts; ++l) {
    const double a = median(t0[l]), b = l == 0 ? 0.0 : median(t1[l]);
    std::printf("%-8s thread 0 %6.2f  thread 1 %6.2f  slower than alone: %+5.1f %%\n", layouts[l].second, a, b,
                100.0 * (std::max(a, b) / reference - 1.0));
  }
}
