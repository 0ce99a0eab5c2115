// The pair kernel's instruction sets (contact/kernel_isa.hpp): every kernel this processor runs
// gives the scalar kernel's forces on the same dense sheared state, and keeps the promise that
// results are bitwise the same for any number of threads.
//
// The state is SS4096 (bench/data/ss4096_start.txt: 4096 polydisperse spheres in steady
// Lees-Edwards shear, about 6.5 contacts per particle) with its LAMMPS-equivalent contact law,
// run long enough for the tangential springs to load and some contacts to slide.
#include <gtest/gtest.h>

#ifdef _OPENMP
#include <omp.h>
#endif

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "boundaries/stress_control.hpp"
#include "cases/packing.hpp"
#include "contact/contact_forces.hpp"
#include "contact/kernel_isa.hpp"
#include "core/threads.hpp"
#include "engine/simulation.hpp"
#include "tests/ss4096_scene.hpp"
#include "tests/contact_setups.hpp"
#include "tests/expect_agree.hpp"

using namespace rheodem;

namespace {

constexpr long kWarmSteps = 300;

Simulation ss4096(KernelIsa isa) {
  Packing start = read_start_file(RHEODEM_BENCH_DATA "/ss4096_start.txt", 1.0);
  PeriodicCell cell(start.box, {true, true, true});
  const SceneConfig s = test::ss4096_scene();
  cell.enable_lees_edwards(s.shear_rate);
  Simulation sim(std::move(start.particles), cell, s.contact, s.dt, s.skin);
  sim.set_streaming_profile(s.shear_rate);
  sim.set_kernel_isa(isa);
  return sim;
}

// The particles sorted by global id (the pair list sorts them spatially at each rebuild).
std::vector<std::size_t> by_id(const Particles& p) {
  std::vector<std::size_t> order(p.n_owned);
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return p.id[a] < p.id[b]; });
  return order;
}

double rms(const std::vector<Vec3>& v, std::size_t n) {
  double s = 0;
  for (std::size_t i = 0; i < n; ++i) s += norm2(v[i]);
  return std::sqrt(s / static_cast<double>(n));
}

}  // namespace

TEST(KernelIsa, ScalarAndTheWidestAreListed) {
  const std::vector<KernelIsa> isas = supported_kernel_isas();
  ASSERT_FALSE(isas.empty());
  EXPECT_EQ(isas.front(), KernelIsa::scalar);
  EXPECT_EQ(isas.back(), best_kernel_isa());
  for (KernelIsa isa : isas) EXPECT_EQ(kernel_isa_from_name(kernel_isa_name(isa)), isa);
  EXPECT_FALSE(kernel_isa_from_name("avx1024").has_value());
}

// One force evaluation on the same state: the same warmed-up scalar run, whose next step is
// evaluated by each kernel. Forces and torques agree with the scalar kernel's to 1e-12 of the
// typical (rms) force, and so do the tangential springs each kernel stored.
TEST(KernelIsa, EveryKernelGivesTheScalarForcesOnADenseShearedState) {
  Simulation reference = ss4096(KernelIsa::scalar);
  reference.run(kWarmSteps);
  reference.step();
  const Particles& ref = reference.particles();
  long touching = 0;
  for (std::size_t k = 0; k < reference.neighbors().n_pairs(); ++k) touching += reference.neighbors().is_touching(k);
  ASSERT_GT(touching, 12000);  // dense: ~6.5 contacts per particle
  const double f_scale = rms(forces(ref), ref.n_owned), t_scale = rms(torques(ref), ref.n_owned);
  ASSERT_GT(f_scale, 0);
  ASSERT_GT(t_scale, 0);  // the springs are loaded: tangential forces exert torques
  const std::vector<std::size_t> ref_order = by_id(ref);
  for (KernelIsa isa : supported_kernel_isas()) {
    Simulation sim = ss4096(KernelIsa::scalar);
    sim.run(kWarmSteps);
    sim.set_kernel_isa(isa);
    sim.step();
    const Particles& p = sim.particles();
    ASSERT_EQ(p.n_owned, ref.n_owned);
    const std::vector<std::size_t> order = by_id(p);
    for (std::size_t q = 0; q < order.size(); ++q) {
      const std::size_t a = ref_order[q], b = order[q];
      ASSERT_EQ(ref.id[a], p.id[b]);
      for (int d = 0; d < 3; ++d) {
        ASSERT_TRUE(std::isfinite(p.ft[b].f[d])) << kernel_isa_name(isa) << ", particle id " << p.id[b];
        ASSERT_LE(std::abs(p.ft[b].f[d] - ref.ft[a].f[d]), 1e-12 * f_scale)
            << kernel_isa_name(isa) << ", force of particle id " << p.id[b] << ", component " << d;
        ASSERT_LE(std::abs(p.ft[b].t[d] - ref.ft[a].t[d]), 1e-12 * t_scale)
            << kernel_isa_name(isa) << ", torque of particle id " << p.id[b] << ", component " << d;
      }
    }
    // The stored springs, pair by pair (the same pair list: same state, same rebuilds).
    const NeighborList& nl = sim.neighbors();
    const NeighborList& nl_ref = reference.neighbors();
    ASSERT_EQ(nl.n_pairs(), nl_ref.n_pairs());
    double s_scale = 0;
    for (std::size_t k = 0; k < nl_ref.n_pairs(); ++k) s_scale = std::max(s_scale, norm(nl_ref.history(k).tangential_spring));
    ASSERT_GT(s_scale, 0);
    for (std::size_t k = 0; k < nl.n_pairs(); ++k)
      for (int d = 0; d < 3; ++d)
        ASSERT_LE(std::abs(nl.history(k).tangential_spring[d] - nl_ref.history(k).tangential_spring[d]), 1e-12 * s_scale)
            << kernel_isa_name(isa) << ", spring of pair " << k;
  }
}

// The 8-lane kernel reads the particles' records (copies of x, v, w, radius and mass that the
// force evaluation fills), the scalar kernel the particle arrays themselves. Under stress control
// the box's remap moves the positions and velocities after the kick and drift, at every step:
// over 200 such steps (rebuilds among them) the two trajectories agree to round-off. (Records
// filled in the kick pass, before the remap, and not moved with it left them 5e-4 apart in
// position within these steps.)
TEST(KernelIsa, RecordsFollowTheRemapUnderStressControl) {
  const auto isas = supported_kernel_isas();
  if (std::find(isas.begin(), isas.end(), KernelIsa::avx512) == isas.end())
    GTEST_SKIP() << "no AVX-512 here: the particle records are the 8-lane kernel's";
  const SceneConfig s = test::ss4096_scene();
  auto run = [&](KernelIsa isa, double& L_y, double& L_y_before) {
    Simulation sim = ss4096(KernelIsa::scalar);
    sim.run(kWarmSteps);
    L_y_before = sim.cell().length().y;
    const double p = sim.measure_stress().stress.m[1][1];
    // A target 20 % above the present sigma_yy: the box shrinks at every step.
    sim.add_control(std::make_unique<StressControl>(
        test::shear_stress_control(1.2 * p, s.shear_rate, s.contact.normal.k1, 1.0, 50 * s.dt), StressControl::Mode::yy));
    sim.set_kernel_isa(isa);
    const std::size_t rebuilds = sim.neighbors().n_rebuilds();
    sim.run(200);
    EXPECT_GT(sim.neighbors().n_rebuilds(), rebuilds) << kernel_isa_name(isa);
    L_y = sim.cell().length().y;
    return sim.particles();
  };
  double L_ref = 0, L_wide = 0, L_before = 0, L_wide_before = 0;
  const Particles ref = run(KernelIsa::scalar, L_ref, L_before);
  const Particles wide = run(KernelIsa::avx512, L_wide, L_wide_before);
  ASSERT_LT(L_ref, L_before * (1 - 1e-5)) << "the control remapped the box";
  EXPECT_LE(std::abs(L_wide - L_ref), 1e-12 * L_ref);
  const double v_scale = rms(ref.v, ref.n_owned);
  const std::vector<std::size_t> a = by_id(ref), b = by_id(wide);
  ASSERT_EQ(a.size(), b.size());
  double dx = 0, dv = 0;
  for (std::size_t q = 0; q < a.size(); ++q) {
    ASSERT_EQ(ref.id[a[q]], wide.id[b[q]]);
    dx = std::max(dx, norm(ref.x[a[q]] - wide.x[b[q]]));
    dv = std::max(dv, norm(ref.v[a[q]] - wide.v[b[q]]));
  }
  std::printf("largest difference: position %.3g (box %.4g), velocity %.3g (rms %.3g)\n", dx, L_ref, dv, v_scale);
  EXPECT_LE(dx, 1e-12 * L_ref);
  EXPECT_LE(dv, 1e-9 * v_scale);
}

// The integrator's main pass 8 particles at a time (engine/wide_integrator.hpp) gives the bits of
// the one-at-a-time pass: SS4096 in constant-volume shear, then under a stress control (whose
// pass also sums the kinetic stress, and whose remaps move the box at every step).
TEST(WideIntegrator, GivesTheOneAtATimeBitsInShearAndUnderStressControl) {
  if (!wide_integrator_available()) GTEST_SKIP() << "no AVX-512 here: only the one-at-a-time pass runs";
  const SceneConfig s = test::ss4096_scene();
  auto run = [&](bool wide, double& L_y) {
    Simulation sim = ss4096(best_kernel_isa());
    sim.use_wide_integrator(wide);
    EXPECT_EQ(sim.wide_integrator(), wide);
    sim.run(kWarmSteps);
    const Particles sheared = sim.particles();
    const double p = sim.measure_stress().stress.m[1][1];
    sim.add_control(std::make_unique<StressControl>(
        test::shear_stress_control(1.2 * p, s.shear_rate, s.contact.normal.k1, 1.0, 50 * s.dt), StressControl::Mode::yy));
    sim.run(200);
    L_y = sim.cell().length().y;
    return std::make_pair(sheared, sim.particles());
  };
  double L_one = 0, L_wide = 0;
  const auto one = run(false, L_one), wide = run(true, L_wide);
  EXPECT_TRUE(test::same_motion_bits(one.first, wide.first)) << "constant-volume shear";
  EXPECT_TRUE(test::same_motion_bits(one.second, wide.second)) << "under the stress control";
  EXPECT_EQ(L_one, L_wide);
}

#ifdef _OPENMP
// Each kernel on its own: 1, 2 and 3 threads (the direct and the chunked paths) give bitwise
// the same trajectory.
TEST(KernelIsa, EveryKernelIsBitwiseTheSameForOneTwoAndThreeThreads) {
  const int saved = omp_get_max_threads();
  for (KernelIsa isa : supported_kernel_isas()) {
    auto run_with = [&](int threads) {
      omp_set_num_threads(threads);
      Simulation sim = ss4096(isa);
      sim.run(kWarmSteps);
      return sim.particles();
    };
    const Particles one = run_with(1);
    for (int threads : {2, 3}) {
      ASSERT_TRUE(test::same_motion_bits(one, run_with(threads))) << kernel_isa_name(isa) << ", " << threads << " threads";
    }
  }
  omp_set_num_threads(saved);
}

namespace {
// The sheared SS4096 state after the warm-up, run on one thread (the reference of the
// thread-count tests below, which then set their own counts).
Simulation warmed_on_one_thread() {
  omp_set_num_threads(1);
  Simulation sim = ss4096(best_kernel_isa());
  sim.run(kWarmSteps);
  return sim;
}

}  // namespace

// The whole-system measurement of the sheared SS4096 state (the elastic energy and the contact
// network, threaded over blocks of owned particles) is bitwise the same for 1, 2, 3 and 5 threads.
TEST(Measurement, EveryThreadCountGivesTheSameBits) {
  const int saved = omp_get_max_threads();
  Simulation sim = warmed_on_one_thread();
  const Measurement one = sim.measure();
  ASSERT_GT(one.elastic_energy, 0.0);
  ASSERT_GT(one.contacts, static_cast<long>(sim.particles().n_owned));
  for (int threads : {2, 3, 5}) {
    omp_set_num_threads(threads);
    const Measurement m = sim.measure();
    EXPECT_EQ(std::memcmp(&m.elastic_energy, &one.elastic_energy, sizeof(double)), 0)
        << threads << " threads: " << m.elastic_energy << " against " << one.elastic_energy;
    EXPECT_EQ(m.contacts, one.contacts) << threads << " threads";
    EXPECT_EQ(std::memcmp(&m.coordination_no_rattlers, &one.coordination_no_rattlers, sizeof(double)), 0)
        << threads << " threads";
    EXPECT_EQ(std::memcmp(&m.rattler_fraction, &one.rattler_fraction, sizeof(double)), 0) << threads << " threads";
  }
  omp_set_num_threads(saved);
}

// The history stash of a rebuild (NeighborList::stash_histories, threaded over ranges of owned
// particles) on the sheared SS4096 state: for 1, 2, 3 and 5 threads the store that a list written
// here from the pair list's own accessors gives: each active pair (touching, not fresh) with the
// particle of lower id, as seen from it (tangential spring negated when that is the partner),
// the keepers in memory order, each keeper's pairs in pair order.
TEST(HistoryStash, EveryThreadCountGivesTheStoreOfThePairsInPairOrder) {
  const int saved = omp_get_max_threads();
  Simulation sim = warmed_on_one_thread();
  const NeighborList& nl = sim.neighbors();
  const Particles& now = sim.particles();
  std::vector<std::vector<StoredHistory>> expected(now.n_owned);
  for (std::size_t i = 0; i < now.n_owned; ++i)
    for (std::uint32_t k = nl.first(i); k < nl.first(i + 1); ++k) {
      const ContactHistory h = nl.history(k);
      if (!nl.is_touching(k) || h.is_fresh()) continue;
      const std::size_t j = nl.partner(k);
      if (now.id[i] < now.id[j]) {
        expected[i].push_back({now.id[j], h});
      } else {
        ContactHistory seen = h;
        seen.tangential_spring = -1.0 * seen.tangential_spring;
        expected[j].push_back({now.id[i], seen});
      }
    }
  std::size_t n_expected = 0;
  for (const auto& e : expected) n_expected += e.size();
  ASSERT_GT(n_expected, now.n_owned);  // the sheared state has more than one contact per particle to keep
  for (int threads : {1, 2, 3, 5}) {
    omp_set_num_threads(threads);
    Particles p = now;
    nl.stash_histories(p);
    ASSERT_EQ(p.history_first.size(), now.n_owned + 1) << threads << " threads";
    ASSERT_EQ(p.history_store.size(), n_expected) << threads << " threads";
    for (std::size_t a = 0; a < now.n_owned; ++a) {
      ASSERT_EQ(p.history_first[a + 1] - p.history_first[a], expected[a].size()) << threads << " threads, keeper " << a;
      for (std::size_t q = 0; q < expected[a].size(); ++q) {
        const StoredHistory& got = p.history_store[p.history_first[a] + q];
        EXPECT_EQ(got.partner, expected[a][q].partner) << threads << " threads, keeper " << a;
        EXPECT_EQ(std::memcmp(&got.history, &expected[a][q].history, sizeof got.history), 0)
            << threads << " threads, keeper " << a << ", partner " << got.partner;
      }
    }
  }
  omp_set_num_threads(saved);
}

// Where the threads' split of the owned particles lies (the balance moves it, OwnedSplit) changes
// no result: a split far from even, with 2 and 3 threads, gives the one-thread trajectory.
TEST(KernelIsa, EveryKernelIsBitwiseTheSameForUnevenThreadSplits) {
  const int saved = omp_get_max_threads();
  for (KernelIsa isa : supported_kernel_isas()) {
    auto run_with = [&](int threads, std::vector<double> pinned) {
      omp_set_num_threads(threads);
      owned_split() = OwnedSplit{};
      owned_split().pinned = std::move(pinned);
      Simulation sim = ss4096(isa);
      sim.run(kWarmSteps);
      EXPECT_EQ(owned_split().bounds.size(), static_cast<std::size_t>(threads > 1 ? threads + 1 : 0));
      return sim.particles();
    };
    const Particles one = run_with(1, {});
    ASSERT_TRUE(test::same_motion_bits(one, run_with(2, {0.0, 0.2, 1.0}))) << kernel_isa_name(isa) << ", 2 threads";
    ASSERT_TRUE(test::same_motion_bits(one, run_with(3, {0.0, 0.05, 0.6, 1.0}))) << kernel_isa_name(isa) << ", 3 threads";
  }
  owned_split() = OwnedSplit{};
  omp_set_num_threads(saved);
}

// Two simulations of the same size in one process, taking turns on 2 threads: the second one's
// plans publish other bounds (a pinned 20/80 split) while the first one's pair list still holds;
// the first one keeps evaluating with its own plan's bounds and gives the one-thread trajectory.
TEST(KernelIsa, SimulationsTakingTurnsKeepTheirOwnThreadSplits) {
  const int saved = omp_get_max_threads();
  const KernelIsa isa = supported_kernel_isas().back();
  owned_split() = OwnedSplit{};
  omp_set_num_threads(1);
  Simulation alone = ss4096(isa);
  alone.run(kWarmSteps);
  omp_set_num_threads(2);
  Simulation first = ss4096(isa);
  first.run(kWarmSteps / 2);
  owned_split().pinned = {0.0, 0.2, 1.0};
  Simulation second = ss4096(isa);
  second.run(10);
  EXPECT_EQ(owned_split().bounds[1], 832u);  // 0.2 of 4096 in grains of 64
  first.run(kWarmSteps - kWarmSteps / 2);
  EXPECT_TRUE(test::same_motion_bits(alone.particles(), first.particles()));
  owned_split() = OwnedSplit{};
  omp_set_num_threads(saved);
}
#endif

// The balance (ThreadChunks::balance) moves the bound half way to where the chunks' measured
// pair-loop times, per particle, make the two ranges cost the same; without times it keeps the
// split it has; bounds are whole grains.
TEST(ThreadBalance, MovesTheBoundHalfWayToEqualMeasuredCost) {
  ThreadChunks chunks;
  owned_split() = OwnedSplit{};
  chunks.balance(1000, 2);  // nothing measured: even
  EXPECT_EQ(owned_split().bounds, (std::vector<std::size_t>{0, 512, 1000}));
  chunks.records.resize(2);
  chunks.records[0].seconds = 3.0;  // 3 s on particles 0 .. 511, 1 s on 512 .. 999
  chunks.records[1].seconds = 1.0;
  chunks.balance(1000, 2);
  // Equal cost at 512 * 2/3 = 341.3, i.e. the fraction 0.3413; half way from 0.5: 0.4207, so
  // 420.7 particles, rounded to the grain (64): 448.
  EXPECT_NEAR(chunks.cut[1], 0.5 * (0.5 + 512.0 * 2.0 / 3.0 / 1000.0), 1e-12);
  EXPECT_EQ(owned_split().bounds, (std::vector<std::size_t>{0, 448, 1000}));
  EXPECT_EQ(chunks.records[0].seconds, 0.0);  // the times start again for the next list
  chunks.balance(1000, 2);  // no new times: the same split
  EXPECT_EQ(owned_split().bounds, (std::vector<std::size_t>{0, 448, 1000}));
  for (std::size_t i : {0ul, 447ul, 448ul, 999ul}) EXPECT_EQ(chunks.chunk_of(i), i < 448 ? 0 : 1) << i;
  // The plan keeps its own bounds: what another simulation publishes does not move them.
  owned_split().bounds = {0, 64, 1000};
  EXPECT_EQ(chunks.owned_range(0), (std::pair<std::size_t, std::size_t>{0, 448}));
  owned_split() = OwnedSplit{};
}

// The contact sums' totals are added per block of ContactSums::kBlock particles, each block by
// the thread whose range holds it. A thread with no particles (more threads than blocks) has the
// empty range [n, n): it must clear no block, or it would clear another thread's block while
// that thread adds to it (a race ThreadSanitizer found at 3 particles on 2 threads).
TEST(ContactSums, EmptyRangeClearsNoBlockAndParticlesAddToTheirBlock) {
  ContactSums s;
  const std::size_t n = ContactSums::kBlock + 3;  // one whole block and a short one
  s.resize(n);
  s.zero(0, ContactSums::kBlock);
  s.zero(ContactSums::kBlock, n);
  for (std::size_t i = 0; i < n; ++i) {
    ContactTally tally;
    tally.virial.m[0][1] = 1.0 + static_cast<double>(i);
    tally.contacts = 2;
    tally.ghost_contacts = i % 2 == 0 ? 1 : 0;
    s.add_particle(i, tally);
  }
  const double expected = 0.5 * static_cast<double>(n) * static_cast<double>(n + 1);
  EXPECT_EQ(s.total_virial().m[0][1], expected);
  EXPECT_EQ(s.total_contacts(), static_cast<long>(2 * n));
  EXPECT_EQ(s.total_ghost_contacts(), static_cast<long>((n + 1) / 2));
  s.zero(n, n);  // what the thread split gives a thread beyond the particles
  EXPECT_EQ(s.total_virial().m[0][1], expected);
  EXPECT_EQ(s.total_contacts(), static_cast<long>(2 * n));
  for (int t = 0; t < 4; ++t) {
    const auto [first, last] = static_range(n, t, 4);
    EXPECT_TRUE(first == last || first % ContactSums::kBlock == 0) << "thread " << t << " starts at " << first;
  }
}

// An owner's contacts may span several blocks of the pair loop: its sums go on from where the
// last block left them, and reach its block of the contact sums once, when the next owner starts
// or the range ends.
TEST(ContactSums, AnOwnerSpanningSeveralBlocksAddsOnce) {
  ContactSums s;
  s.resize(2 * ContactSums::kBlock);
  s.zero(0, 2 * ContactSums::kBlock);
  OwnerSums kept;
  kept.start(5, s);
  kept.tally.virial.m[2][2] = 0.25;
  kept.tally.contacts = 1;
  kept.start(5, s);  // the next block of the loop, the same owner: the sums go on
  EXPECT_EQ(kept.tally.virial.m[2][2], 0.25);
  kept.tally.virial.m[2][2] += 0.5;
  kept.tally.contacts += 2;
  kept.tally.ghost_contacts = 1;
  EXPECT_EQ(s.total_contacts(), 0) << "nothing added while the owner's contacts go on";
  kept.start(ContactSums::kBlock + 1, s);  // the next owner, in the next block
  EXPECT_EQ(s.block_virial[0].m[2][2], 0.75);
  EXPECT_EQ(s.block_contacts[0], 3);
  EXPECT_EQ(s.block_ghost_contacts[0], 1);
  EXPECT_EQ(kept.tally.contacts, 0) << "a new owner starts from zero";
  kept.tally.contacts = 4;
  kept.finish(s);
  EXPECT_EQ(s.block_contacts[1], 4);
  EXPECT_EQ(s.total_contacts(), 7);
  kept.finish(s);  // nothing kept: adds nothing
  EXPECT_EQ(s.total_contacts(), 7);
}
