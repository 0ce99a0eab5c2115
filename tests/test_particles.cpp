// Particles::permute, the reorder of every rebuild: each field and each stashed history moves
// with its particle, and a repeated reorder of the same number of particles allocates nothing
// (the arrays and their spares keep their storage: fresh pages cost 5 % of a run at 262144
// particles). Allocations are counted by replacing the global operator new
// in this test program, or, in a sanitizer build (whose runtime defines operator new), by the
// sanitizer's allocation hook.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <new>
#include <numeric>
#include <random>
#include <vector>

#include "core/particles.hpp"

#if defined(__SANITIZE_THREAD__) || defined(__SANITIZE_ADDRESS__)
#define RHEODEM_SANITIZED 1
#elif defined(__has_feature)
#if __has_feature(thread_sanitizer) || __has_feature(address_sanitizer)
#define RHEODEM_SANITIZED 1
#endif
#endif

namespace {
bool counting = false;
long allocations = 0;
}  // namespace

#ifdef RHEODEM_SANITIZED
#include <sanitizer/allocator_interface.h>
namespace {
void on_allocation(const volatile void*, std::size_t) {
  if (counting) ++allocations;
}
void on_free(const volatile void*) {}
const int hooks_installed = __sanitizer_install_malloc_and_free_hooks(on_allocation, on_free);
}  // namespace
#else
void* operator new(std::size_t n) {
  if (counting) ++allocations;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
#endif

using namespace rheodem;

namespace {

constexpr std::size_t kN = 500;

// kN particles with distinct values in every field (v_half, w_half on) and 0..3 stashed
// histories each.
Particles distinct_particles() {
  Particles p;
  p.keep_half_step(true);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (std::size_t i = 0; i < kN; ++i) {
    const double s = static_cast<double>(i);
    p.add(static_cast<std::int64_t>(1000 + i), 0.4 + 0.2 * u(rng), 1.0 + u(rng), {s, 2 * s, 3 * s}, {-s, s, 0.5 * s},
          {s, -s, 0.25 * s}, static_cast<int>(i % 3));
    p.v_half[i] = {s + 0.5, 0, 0};
    p.w_half[i] = {0, s + 0.5, 0};
    p.ft[i].f = {s, 0, 1};
    p.ft[i].t = {0, s, 1};
  }
  p.history_first.assign(kN + 1, 0);
  for (std::size_t i = 0; i < kN; ++i) {
    for (std::size_t h = 0; h < i % 4; ++h)
      p.history_store.push_back({static_cast<std::int64_t>(i * 10 + h), ContactHistory{{static_cast<double>(i), 0, 0}, {}, 0, 0}});
    p.history_first[i + 1] = static_cast<std::uint32_t>(p.history_store.size());
  }
  return p;
}

std::vector<std::uint32_t> shuffled(unsigned seed) {
  std::vector<std::uint32_t> order(kN);
  std::iota(order.begin(), order.end(), 0u);
  std::shuffle(order.begin(), order.end(), std::mt19937_64(seed));
  return order;
}

}  // namespace

TEST(Particles, PermuteMovesEveryFieldAndHistoryWithItsParticle) {
  const Particles before = distinct_particles();
  Particles p = before;
  const std::vector<std::uint32_t> order = shuffled(3);
  p.permute(order);
  ASSERT_EQ(p.n_owned, kN);
  ASSERT_EQ(p.history_first.size(), kN + 1);
  ASSERT_EQ(p.history_store.size(), before.history_store.size());
  for (std::size_t k = 0; k < kN; ++k) {
    const std::size_t o = order[k];
    EXPECT_EQ(p.id[k], before.id[o]);
    EXPECT_EQ(p.species[k], before.species[o]);
    EXPECT_EQ(p.radius[k], before.radius[o]);
    EXPECT_EQ(p.mass[k], before.mass[o]);
    EXPECT_EQ(p.inv_mass[k], before.inv_mass[o]);
    EXPECT_EQ(p.inv_inertia[k], before.inv_inertia[o]);
    for (int d = 0; d < 3; ++d) {
      EXPECT_EQ(p.x[k][d], before.x[o][d]);
      EXPECT_EQ(p.v[k][d], before.v[o][d]);
      EXPECT_EQ(p.w[k][d], before.w[o][d]);
      EXPECT_EQ(p.ft[k].f[d], before.ft[o].f[d]);
      EXPECT_EQ(p.ft[k].t[d], before.ft[o].t[d]);
      EXPECT_EQ(p.v_half[k][d], before.v_half[o][d]);
      EXPECT_EQ(p.w_half[k][d], before.w_half[o][d]);
    }
    const std::uint32_t n = p.history_first[k + 1] - p.history_first[k];
    ASSERT_EQ(n, before.history_first[o + 1] - before.history_first[o]) << "particle " << k;
    for (std::uint32_t h = 0; h < n; ++h) {
      const StoredHistory& got = p.history_store[p.history_first[k] + h];
      const StoredHistory& want = before.history_store[before.history_first[o] + h];
      EXPECT_EQ(got.partner, want.partner);
      EXPECT_EQ(got.history.tangential_spring.x, want.history.tangential_spring.x);
    }
  }
}

// The first reorder sizes the spares; the next ones of the same particles allocate nothing.
TEST(Particles, RepeatedPermutesAllocateNothing) {
#ifdef RHEODEM_SANITIZED
  ASSERT_NE(hooks_installed, 0) << "the sanitizer's allocation hooks could not be installed";
#endif
  Particles p = distinct_particles();
  p.permute(shuffled(5));
  const std::vector<std::uint32_t> second = shuffled(6), third = shuffled(7);
  allocations = 0;
  counting = true;
  p.permute(second);
  p.permute(third);
  counting = false;
  EXPECT_EQ(allocations, 0);
  // The counter itself counts: a copy of the particles allocates.
  counting = true;
  const Particles copy = p;
  counting = false;
  EXPECT_EQ(copy.x[kN - 1].x, p.x[kN - 1].x);
  EXPECT_GE(allocations, 1);
}
