// The pair list must hold exactly the pairs that brute force finds with the (sheared) minimum
// image: none missing, none twice, for wide size distributions and any Lees-Edwards offset.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <random>
#include <set>
#include <tuple>

#include "core/periodic_cell.hpp"
#include "cases/packing.hpp"
#include "core/neighbor_list.hpp"
#include "engine/simulation.hpp"
#include "parallel/halo.hpp"

using namespace rheodem;

namespace {

using PairSet = std::set<std::pair<std::int64_t, std::int64_t>>;

// Minimum-image separation in a cuboid whose y images are shifted by `offset` in x.
Vec3 sheared_minimum_image(Vec3 d, const Vec3& L, double offset) {
  const double iy = std::round(d.y / L.y);
  d.x -= iy * offset;
  d.y -= iy * L.y;
  d.x -= std::round(d.x / L.x) * L.x;
  d.z -= std::round(d.z / L.z) * L.z;
  return d;
}

PairSet brute_force_pairs(const Particles& p, const PeriodicCell& cell, double skin) {
  PairSet pairs;
  for (std::size_t a = 0; a < p.n_owned; ++a)
    for (std::size_t b = a + 1; b < p.n_owned; ++b) {
      const Vec3 d = sheared_minimum_image(p.x[a] - p.x[b], cell.length(), cell.shear_offset());
      const double cut = p.radius[a] + p.radius[b] + skin;
      if (norm2(d) < cut * cut) pairs.insert(std::minmax(p.id[a], p.id[b]));
    }
  return pairs;
}

// Builds halo + list; returns the pairs as global-id pairs and counts duplicates.
// wide: the 8-candidate search where the processor has it (NeighborList::use_wide_search).
PairSet list_pairs(Particles& p, const PeriodicCell& cell, double skin, int& duplicates, bool wide) {
  double r_max = 0;
  for (double r : p.radius) r_max = std::max(r_max, r);
  const double width = 2 * r_max + skin;
  Halo halo;
  halo.build(p, cell, Domain{}, width);
  NeighborList nl(skin);
  nl.use_wide_search(wide);
  nl.build(p, Vec3{-width, -width, -width}, cell.length() + Vec3{width, width, width});
  PairSet pairs;
  duplicates = 0;
  for (std::size_t i = 0; i < p.n_owned; ++i)
    for (std::uint32_t k = nl.first(i); k < nl.first(i + 1); ++k) {
      const std::size_t j = nl.partner(k);
      // Only pairs whose actual separation is inside the cut-off (the list may hold more
      // only if the cut-off test were loose; it is exact, so every listed pair counts).
      if (!pairs.insert(std::minmax(p.id[i], p.id[j])).second) ++duplicates;
    }
  return pairs;
}

Particles polydisperse_gas(double w, double phi, std::uint64_t seed, Vec3& box) {
  const double d_mean = 1.0, d_min = 2 * d_mean / (1 + w);
  Packing pk = random_packing(1500, d_min, w * d_min, 1.0, phi, seed);
  box = pk.box;
  return std::move(pk.particles);
}

}  // namespace

TEST(NeighborList, EqualsBruteForcePeriodicPolydisperse) {
  for (double w : {1.0, 2.0, 3.0}) {
    Vec3 box;
    Particles p = polydisperse_gas(w, 0.35, 7 + static_cast<int>(w), box);
    PeriodicCell cell(box, {true, true, true});
    const double skin = 0.15;
    const PairSet expected = brute_force_pairs(p, cell, skin);
    for (bool wide : {false, true}) {
      int dup = 0;
      const PairSet got = list_pairs(p, cell, skin, dup, wide);
      EXPECT_EQ(dup, 0) << "w = " << w << ", wide " << wide;
      EXPECT_EQ(got, expected) << "w = " << w << ", wide " << wide;
    }
    EXPECT_GT(expected.size(), p.n_owned) << "the test packing must have many neighbour pairs";
  }
}

TEST(NeighborList, EqualsBruteForceLeesEdwardsAnyOffset) {
  Vec3 box;
  Particles base = polydisperse_gas(3.0, 0.35, 11, box);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0, 1);
  // Random offsets, including offsets of very many box lengths of accumulated strain.
  std::vector<double> offsets = {0.0, 0.5 * box.x, 1e-9, box.x - 1e-9};
  for (int k = 0; k < 6; ++k) offsets.push_back(u(rng) * box.x);
  for (double many : {1e3, 1e6, 1e9}) offsets.push_back(many * box.x + u(rng) * box.x);
  for (double off : offsets) {
    Particles p = base;
    PeriodicCell cell(box, {true, true, true});
    cell.enable_lees_edwards(0.1, off);
    ASSERT_GE(cell.shear_offset(), 0.0);
    ASSERT_LT(cell.shear_offset(), box.x);
    const double skin = 0.1;
    const PairSet expected = brute_force_pairs(p, cell, skin);
    for (bool wide : {false, true}) {
      int dup = 0;
      const PairSet got = list_pairs(p, cell, skin, dup, wide);
      EXPECT_EQ(dup, 0) << "offset " << off << ", wide " << wide;
      EXPECT_EQ(got, expected) << "offset " << off << ", wide " << wide;
    }
  }
}

// The 8-candidate search must give the one-at-a-time search's list, pair for pair in the same
// order (the pair order fixes the force sums' order, so the trajectories stay bitwise the same):
// a sheared packing whose pairs straddle every face, and runs of members of every length.
TEST(NeighborList, WideSearchListsThePairsInTheSameOrder) {
  NeighborList probe;
  probe.use_wide_search(true);
  if (!probe.wide_search()) GTEST_SKIP() << "this processor has no AVX-512: only the one-at-a-time search runs";
  Vec3 box;
  Particles p = polydisperse_gas(3.0, 0.4, 23, box);
  PeriodicCell cell(box, {true, true, true});
  cell.enable_lees_edwards(0.1, 0.3 * box.x);
  double r_max = 0;
  for (double r : p.radius) r_max = std::max(r_max, r);
  const double skin = 0.3, width = 2 * r_max + skin;
  Halo halo;
  halo.build(p, cell, Domain{}, width);
  ASSERT_GT(p.size(), p.n_owned) << "the test needs ghosts (the id rule)";
  std::vector<std::vector<std::uint32_t>> lists;
  for (bool wide : {false, true}) {
    NeighborList nl(skin);
    nl.use_wide_search(wide);
    ASSERT_EQ(nl.wide_search(), wide);
    nl.build(p, Vec3{-width, -width, -width}, cell.length() + Vec3{width, width, width});
    std::vector<std::uint32_t> flat;
    for (std::size_t i = 0; i < p.n_owned; ++i) {
      flat.push_back(0xffffffffu);  // each owner's pairs apart
      for (std::uint32_t k = nl.first(i); k < nl.first(i + 1); ++k) flat.push_back(nl.partner(k));
    }
    lists.push_back(flat);
  }
  EXPECT_GT(lists[0].size(), 4 * p.n_owned) << "a dense packing has several pairs per particle";
  EXPECT_EQ(lists[0], lists[1]);
}

TEST(LeesEdwards, OffsetStaysWrappedAndExactOverLongRuns) {
  // 10^6 box lengths of accumulated strain in many small steps with rebuilds in between: the
  // wrapped offset must match the exact accumulated offset modulo L_x.
  PeriodicCell cell(Vec3{10, 10, 10}, {true, true, true});
  const double rate = 0.7, dt = 1.0;  // offset grows by 7 per step
  cell.enable_lees_edwards(rate);
  const long steps = 1'428'572;         // ~1e6 box lengths
  for (long s = 0; s < steps; ++s) {
    cell.advance(dt);
    if (s % 100 == 0) cell.start_halo_build();
  }
  cell.start_halo_build();
  const double exact = std::fmod(static_cast<double>(steps) * 7.0, 10.0);
  EXPECT_NEAR(cell.shear_offset(), exact, 1e-6);
  EXPECT_LT(cell.shear_offset(), 10.0);
}

TEST(LeesEdwards, CrossingParticleKeepsFluctuationVelocity) {
  PeriodicCell cell(Vec3{10, 10, 10}, {true, true, true});
  const double rate = 0.3;
  cell.enable_lees_edwards(rate, 3.7);
  Vec3 x{2.0, 10.2, 5.0}, v{rate * 10.2 + 0.05, 0.1, -0.02};
  const double fluct_before = v.x - rate * x.y;
  cell.wrap(x, v);
  EXPECT_NEAR(x.y, 0.2, 1e-12);
  EXPECT_NEAR(x.x, 2.0 - 3.7 + 10.0, 1e-12);
  EXPECT_NEAR(v.x - rate * x.y, fluct_before, 1e-12);
  EXPECT_DOUBLE_EQ(v.y, 0.1);
}

namespace {

// Force on particle `which` (by global id) after one force evaluation.
Vec3 force_on(Simulation& sim, std::int64_t gid) {
  sim.initialise();
  const Particles& p = sim.particles();
  for (std::size_t i = 0; i < p.n_owned; ++i)
    if (p.id[i] == gid) return p.ft[i].f;
  return {};
}

ContactParams simple_contact() {
  ContactParams cp;
  cp.normal.k1 = cp.normal.k2max = 1e4;
  cp.normal.gamma = 5.0;
  cp.tangential = {2860, 1.0, 0.5, 0.5};
  return cp;
}

}  // namespace

TEST(LeesEdwards, PairAcrossShearedFaceFeelsSameForceAsUnshearedPair) {
  const Vec3 L{10, 10, 10};
  const double rate = 0.4, offset = 3.3;
  // A near the bottom face, B near the top face: B's lower image (iy = -1) sits at
  // (x_B - offset, y_B - L_y) with velocity v_B - rate * L_y, overlapping A.
  const Vec3 xa{5.0, 0.3, 5.0}, va{0.1, 0.0, 0.0};
  const Vec3 image_b{5.4, -0.35, 5.1}, image_vb{-0.2, 0.05, 0.0};
  Particles sheared;
  sheared.add(0, 0.5, 1.0, xa, va);
  sheared.add(1, 0.5, 1.0, image_b + Vec3{offset, L.y, 0}, image_vb + Vec3{rate * L.y, 0, 0});
  PeriodicCell le(L, {true, true, true});
  le.enable_lees_edwards(rate, offset);
  Simulation a(std::move(sheared), le, simple_contact(), 1e-4, 0.1);

  // The same relative geometry and velocity in the middle of an ordinary periodic box.
  const Vec3 shift{0, 5, 0};
  Particles plain;
  plain.add(0, 0.5, 1.0, xa + shift, va);
  plain.add(1, 0.5, 1.0, image_b + shift, image_vb);
  Simulation b(std::move(plain), PeriodicCell(L, {true, true, true}), simple_contact(), 1e-4, 0.1);

  const Vec3 fa = force_on(a, 0), fb = force_on(b, 0);
  ASSERT_GT(norm(fb), 0.0);
  EXPECT_NEAR(fa.x, fb.x, 1e-12 * norm(fb));
  EXPECT_NEAR(fa.y, fb.y, 1e-12 * norm(fb));
  EXPECT_NEAR(fa.z, fb.z, 1e-12 * norm(fb));
  const Vec3 fa1 = force_on(a, 1);
  EXPECT_NEAR(norm(fa1 + fa), 0.0, 1e-12 * norm(fb));  // Newton's third law across the face
}

namespace {

// The rebuild test measures displacements relative to the mean flow (shear and box stretch):
// between rebuilds no pair may come into contact that the list does not hold. Grains that
// feel no contact force (zero stiffness) and overlap freely, moving with the shear plus a
// constant fluctuation velocity; when that is small, nearly all relative motion is the mean flow's, so a test that
// ignored the affine part would rebuild almost never and miss the contacts the flow brings
// (checked by breaking it). The box breathes in y and in x, remapped inside the step where the
// stress control remaps it. At every step the contacts of the listed pairs must equal the
// brute-force contacts. `in_reduction`: the test's displacement is taken before the controls,
// in the step's reduction, and bounded through the remaps since (as on ranks whose halo refresh
// does not reach every other rank), instead of after them. `fluctuation`: the spread of the
// velocities about the shear flow; when large, the non-affine displacements set the rebuilds.
void expect_no_contact_missed_under_shear_and_remap(bool in_reduction, double fluctuation) {
  // Remaps where the stress control does: after the kick, drift and the step's reduction,
  // before the rebuild test. Now and then a large one (5 %), which the bound must follow.
  struct BreathingBox : BoundaryControl {
    void apply(Simulation& sim, double) override {
      const long s = sim.step_count() + 1;
      if (s % 7 == 0) sim.remap_length(1, sim.cell().length().y * (1.0 + 2e-3 * std::sin(0.01 * s)));
      if (s % 11 == 0) sim.remap_length(0, sim.cell().length().x * (1.0 - 1e-3 * std::cos(0.013 * s)));
      if (s % 97 == 0) sim.remap_length(1, sim.cell().length().y * (s % 194 == 0 ? 0.95 : 1.05));
    }
  };
  Packing pk = random_packing(400, 2.0 / 3.0, 4.0 / 3.0, 1.0, 0.30, 21);  // w = 2
  const Vec3 box = pk.box;
  const Particles& gas = pk.particles;
  const double grow = std::cbrt(0.60 / 0.30), rate = 3.0;
  std::mt19937_64 rng(8);
  std::normal_distribution<double> g(0.0, fluctuation);
  Particles p;
  for (std::size_t i = 0; i < gas.n_owned; ++i)
    p.add(gas.id[i], grow * gas.radius[i], 1.0, gas.x[i], {rate * gas.x[i].y + g(rng), g(rng), g(rng)});
  PeriodicCell cell(box, {true, true, true});
  cell.enable_lees_edwards(rate, 0.37 * box.x);
  ContactParams ghostly;  // zero stiffness, no friction: every particle keeps its velocity
  ghostly.normal.k1 = ghostly.normal.k2max = 0;
  ghostly.normal.gamma = 0;
  ghostly.tangential = {0, 0, 0, 0};
  Simulation sim(std::move(p), cell, ghostly, 2e-4, 0.1);
  sim.set_streaming_profile(rate);
  sim.add_control(std::make_unique<BreathingBox>());
  if (in_reduction) sim.take_displacement_in_reduction();
  sim.initialise();
  const long rebuilds_at_start = sim.neighbors().n_rebuilds();
  long compared_contacts = 0;
  for (int s = 1; s <= 1500; ++s) {
    sim.step();
    const Particles& q = sim.particles();
    PairSet listed;
    const NeighborList& nl = sim.neighbors();
    for (std::size_t i = 0; i < q.n_owned; ++i)
      for (std::uint32_t k = nl.first(i); k < nl.first(i + 1); ++k) {
        const std::uint32_t j = nl.partner(k);
        const double rs = q.radius[i] + q.radius[j];
        if (norm2(q.x[i] - q.x[j]) < rs * rs) listed.insert(std::minmax(q.id[i], q.id[j]));
      }
    const PairSet touching = brute_force_pairs(q, sim.cell(), 0.0);
    ASSERT_EQ(listed, touching) << "step " << s << ": a contact is missing from the pair list";
    // The halo keeps only the images that listed pairs read (Halo::prune at every rebuild).
    const std::vector<std::uint8_t> read = nl.ghosts_in_pairs(q.n_owned, q.n_ghost());
    ASSERT_EQ(std::count(read.begin(), read.end(), 0), 0) << "step " << s << ": a ghost no pair reads";
    compared_contacts += static_cast<long>(touching.size());
  }
  const long rebuilds = sim.neighbors().n_rebuilds() - rebuilds_at_start;
  std::printf("1500 steps, %ld rebuilds, %ld contacts compared\n", rebuilds, compared_contacts);
  EXPECT_GT(compared_contacts, 1500L * 400) << "the overlapping packing must be dense";
  EXPECT_GE(rebuilds, 5) << "the test must cross rebuilds";
}

}  // namespace

TEST(NeighborList, NoContactMissedBetweenRebuildsUnderShearAndRemap) {
  expect_no_contact_missed_under_shear_and_remap(false, 0.05);
}

// Fluctuations 200 times larger, of the order of the shear flow's velocities: now they set the
// rebuilds (a test that left out the non-affine displacement misses a contact within 20 steps:
// checked by breaking it), with the displacement taken after the controls and before them.
TEST(NeighborList, NoContactMissedWhenTheDisplacementIsTakenBeforeTheRemaps) {
  expect_no_contact_missed_under_shear_and_remap(false, 10.0);
  expect_no_contact_missed_under_shear_and_remap(true, 10.0);
}

// The pair loop's cache order (core/neighbor_list.hpp): a pair of two owned particles is listed
// at the one later in memory, a pair with a ghost at the owned particle where it has the lower
// id (the rule ranks share: a pair across a rank boundary is computed once).
TEST(NeighborList, PairsAreListedAtTheLaterOwnedParticleOrTheLowerIdWithAGhost) {
  Vec3 box;
  Particles p = polydisperse_gas(2.0, 0.35, 3, box);
  // Memory order unrelated to the ids, as after a spatial sort.
  std::vector<std::uint32_t> order(p.n_owned);
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = static_cast<std::uint32_t>(i);
  std::shuffle(order.begin(), order.end(), std::mt19937_64(4));
  p.permute(order);
  PeriodicCell cell(box, {true, true, true});
  double r_max = 0;
  for (double r : p.radius) r_max = std::max(r_max, r);
  const double skin = 0.15, width = 2 * r_max + skin;
  Halo halo;
  halo.build(p, cell, Domain{}, width);
  NeighborList nl(skin);
  nl.build(p, Vec3{-width, -width, -width}, cell.length() + Vec3{width, width, width});
  long owned_pairs = 0, ghost_pairs = 0;
  for (std::size_t i = 0; i < p.n_owned; ++i)
    for (std::uint32_t k = nl.first(i); k < nl.first(i + 1); ++k) {
      const std::size_t j = nl.partner(k);
      if (j < p.n_owned) {
        EXPECT_LT(j, i) << "owned pair listed at the earlier particle";
        ++owned_pairs;
      } else {
        EXPECT_GT(p.id[j], p.id[i]) << "pair with a ghost listed at the higher id";
        ++ghost_pairs;
      }
    }
  EXPECT_GT(owned_pairs, 1000);
  EXPECT_GT(ghost_pairs, 100);
}

// A contact's history is stored with the particle of lower id, as seen from it, whichever
// particle lists the pair; after the particles change order (a rebuild's sort) the other one may
// list it, and must get the same history from its own view: the tangential spring, which
// integrates the relative tangential velocity, with the opposite sign; the rolling and torsion
// springs and the largest overlap unchanged (both factors of their velocities change sign).
TEST(NeighborList, HistoryFollowsThePairWhicheverParticleListsIt) {
  Particles p;
  p.add(9, 0.5, 1.0, {2.0, 2.0, 2.0});
  p.add(5, 0.5, 1.0, {2.9, 2.1, 2.0});
  p.add(7, 0.5, 1.0, {2.1, 2.9, 2.05});  // touches id 9 only
  const ContactHistory h{{0.01, -0.02, 0.003}, {0.004, 0.005, -0.006}, 0.007, 0.02};
  auto same = [](const Vec3& a, const Vec3& b) { return a.x == b.x && a.y == b.y && a.z == b.z; };
  auto only_pair = [](const NeighborList& nl, const Particles& q, std::int64_t a, std::int64_t b) {
    for (std::size_t i = 0; i < q.n_owned; ++i)
      for (std::uint32_t k = nl.first(i); k < nl.first(i + 1); ++k)
        if (std::minmax(q.id[i], q.id[nl.partner(k)]) == std::minmax(a, b)) return std::pair<std::size_t, std::uint32_t>{i, k};
    ADD_FAILURE() << "pair " << a << "-" << b << " not listed";
    return std::pair<std::size_t, std::uint32_t>{0, 0};
  };
  const Vec3 lo{0, 0, 0}, hi{5, 5, 5};
  NeighborList nl(0.1);
  nl.build(p, lo, hi);
  auto [i, k] = only_pair(nl, p, 9, 5);
  ASSERT_EQ(p.id[i], 5) << "listed at the later particle, id 5";  // its view is the lower id's
  nl.set_history(k, h);
  nl.touching(k) = 1;
  nl.stash_histories(p);
  ASSERT_EQ(p.history_store.size(), 1u);
  EXPECT_EQ(p.history_first[1] - p.history_first[0], 0u);  // id 9 keeps nothing
  EXPECT_EQ(p.history_store[0].partner, 9);
  EXPECT_TRUE(same(p.history_store[0].history.tangential_spring, h.tangential_spring));

  // Reverse the order: id 9 is now the later particle and lists the pair, from its own view.
  p.permute({2, 1, 0});
  nl.build(p, lo, hi);
  std::tie(i, k) = only_pair(nl, p, 9, 5);
  ASSERT_EQ(p.id[i], 9);
  nl.restore_histories(p);
  ASSERT_TRUE(nl.is_touching(k));
  const ContactHistory got = nl.history(k);
  EXPECT_TRUE(same(got.tangential_spring, -1.0 * h.tangential_spring));
  EXPECT_TRUE(same(got.rolling_spring, h.rolling_spring));
  EXPECT_EQ(got.torsion_spring, h.torsion_spring);
  EXPECT_EQ(got.max_overlap, h.max_overlap);
  // The untouched pair 9-7 stays fresh.
  std::tie(i, k) = only_pair(nl, p, 9, 7);
  EXPECT_FALSE(nl.is_touching(k));

  // Stashed again from id 9's view, it is back with id 5, as first stored.
  nl.stash_histories(p);
  ASSERT_EQ(p.history_store.size(), 1u);
  EXPECT_EQ(p.history_store[0].partner, 9);
  EXPECT_TRUE(same(p.history_store[0].history.tangential_spring, h.tangential_spring));
}

// A list told that the law keeps only the tangential spring (NeighborList::keep_rest_history)
// holds no rest array, and carries the spring across a rebuild as a list with the rest does.
TEST(NeighborList, WithoutTheRestHistoryTheSpringStillFollowsThePair) {
  Particles p;
  p.add(9, 0.5, 1.0, {2.0, 2.0, 2.0});
  p.add(5, 0.5, 1.0, {2.9, 2.1, 2.0});
  const ContactHistory h{{0.01, -0.02, 0.003}, {0.004, 0.005, -0.006}, 0.007, 0.02};
  const Vec3 lo{0, 0, 0}, hi{5, 5, 5};
  NeighborList nl(0.1);
  nl.keep_rest_history(false);
  nl.build(p, lo, hi);
  ASSERT_EQ(nl.n_pairs(), 1u);
  EXPECT_EQ(nl.rest_data(), nullptr);
  nl.set_history(0, h);
  nl.touching(0) = 1;
  const ContactHistory kept = nl.history(0);
  EXPECT_EQ(kept.tangential_spring.x, h.tangential_spring.x);
  EXPECT_EQ(kept.tangential_spring.y, h.tangential_spring.y);
  EXPECT_EQ(kept.tangential_spring.z, h.tangential_spring.z);
  EXPECT_EQ(norm2(kept.rolling_spring), 0.0);  // dropped: the law would not read it
  EXPECT_EQ(kept.torsion_spring, 0.0);
  EXPECT_EQ(kept.max_overlap, 0.0);

  nl.stash_histories(p);
  p.permute({1, 0});
  nl.build(p, lo, hi);
  nl.restore_histories(p);
  ASSERT_EQ(nl.n_pairs(), 1u);
  ASSERT_TRUE(nl.is_touching(0));
  EXPECT_EQ(nl.history(0).tangential_spring.x, -h.tangential_spring.x);  // now seen from id 9
  EXPECT_EQ(nl.history(0).tangential_spring.z, -h.tangential_spring.z);
}

// The simulation keeps the rest history exactly for the laws that use it.
TEST(NeighborList, SimulationKeepsTheRestHistoryOnlyForLawsThatUseIt) {
  Vec3 box;
  Particles gas = polydisperse_gas(2.0, 0.3, 11, box);
  auto simulation = [&](const ContactParams& cp) {
    return Simulation(gas, PeriodicCell(box, {true, true, true}), cp, 1e-4, 0.1);
  };
  ContactParams linear;
  linear.normal.k1 = linear.normal.k2max = 1e5;
  linear.tangential = {2e4, 0, 0.5, 0.5};
  EXPECT_FALSE(simulation(linear).neighbors().keeps_rest_history());
  ContactParams rolling = linear;
  rolling.rolling = {1e3, 0, 0.1};
  EXPECT_TRUE(simulation(rolling).neighbors().keeps_rest_history());
  ContactParams hysteretic = linear;
  hysteretic.normal.k2max = 5e5;
  hysteretic.normal.phi_f = 0.05;
  EXPECT_TRUE(simulation(hysteretic).neighbors().keeps_rest_history());
}
