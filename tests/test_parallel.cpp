// Domain decomposition must not change the physics: a run on 2 ranks follows the serial
// trajectory to round-off, with the particle set conserved, histories migrating with their
// particles and sheared images reaching the right rank. Threads that work like ranks (a thread
// team, parallel/thread_team.hpp) must do the same, and give the trajectory of as many ranks.
// Run with mpirun -np 2.
#include <gtest/gtest.h>
#include <mpi.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <random>
#include <set>

#include "cases/packing.hpp"
#include "contact/parameter_helpers.hpp"
#include "analysis/output/checkpoint.hpp"
#include "engine/simulation.hpp"
#include "parallel/shared_mailbox.hpp"
#include "parallel/thread_team.hpp"
#include "tests/contact_setups.hpp"
#include "tests/expect_agree.hpp"
#include "tests/gather_state.hpp"

using namespace rheodem;

namespace {

int world_rank() { int r; MPI_Comm_rank(MPI_COMM_WORLD, &r); return r; }

ContactParams frictional() { return test::linear_contact(1e5, 0.8, test::pair_mass(0.5, 1.0), 0.3); }
double contact_time() { return test::undamped_contact_time(1e5, test::pair_mass(0.5, 1.0)); }

// Dense, agitated, overlapping polydisperse packing (the same on every rank).
Packing dense_scene(std::uint64_t seed) {
  Packing gas = random_packing(600, 2.0 / 3.0, 4.0 / 3.0, 1.0, 0.35, seed);
  Packing out;
  out.box = gas.box;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 0.3);
  const double grow = std::cbrt(0.62 / 0.35);
  for (std::size_t i = 0; i < gas.particles.n_owned; ++i)
    out.particles.add(gas.particles.id[i], grow * gas.particles.radius[i], 1.0, gas.particles.x[i],
                      {g(rng), g(rng), g(rng)}, {g(rng), g(rng), g(rng)});
  return out;
}

using rheodem::test::gather_state;
using rheodem::test::states_agree;

// The dense packing under Lees-Edwards shear at rate 1 (streaming profile set), on `dom`.
Simulation sheared_dense_scene(Domain dom) {
  const double rate = 1.0;
  Packing pk = dense_scene(21);
  PeriodicCell cell(pk.box, {true, true, true});
  cell.enable_lees_edwards(rate, 0.3 * pk.box.x);
  for (std::size_t i = 0; i < pk.particles.n_owned; ++i) pk.particles.v[i].x += rate * pk.particles.x[i].y;
  Simulation sim(std::move(pk.particles), cell, frictional(), contact_time() / 50, 0.1, dom);
  sim.set_streaming_profile(rate);
  return sim;
}

// Steps both runs side by side; no particle may be lost or doubled between the ranks.
void step_side_by_side(Simulation& serial, Simulation& parallel, int steps) {
  const long n = serial.global_count();
  for (int s = 0; s < steps; ++s) {
    serial.step();
    parallel.step();
    ASSERT_EQ(parallel.global_count(), n) << "step " << s;
  }
}

void compare_with_serial(std::array<int, 3> dims) {
  Simulation serial = sheared_dense_scene(Domain{});
  Simulation parallel = sheared_dense_scene(Domain(MPI_COMM_WORLD, dims));
  ASSERT_NO_FATAL_FAILURE(step_side_by_side(serial, parallel, 200));
  EXPECT_GT(serial.neighbors().n_rebuilds(), 3u);
  test::Difference dx;
  EXPECT_TRUE(states_agree(gather_state(serial), gather_state(parallel), 1e-10 * serial.cell().length().x, 6, &dx));
  const Measurement ms = serial.measure(), mp = parallel.measure();
  if (world_rank() == 0)
    std::printf("dims %d x %d x %d: max |state difference| after 200 steps %.2e, pressure %.12g vs %.12g\n",
                dims[0], dims[1], dims[2], dx.largest, ms.pressure, mp.pressure);
  EXPECT_NEAR(mp.pressure / ms.pressure, 1.0, 1e-10);
  EXPECT_NEAR(mp.tau / ms.tau, 1.0, 1e-10);
  EXPECT_EQ(mp.contacts, ms.contacts);
}

using State = test::ParticleStates;

// The sheared dense scene on a team of n threads that work like ranks, `steps` steps: the
// particle count checked at every step (collectively), then every member's particles gathered,
// and the measurement at the end, as member 0 sees them.
struct TeamRun {
  State state;
  Measurement measurement;
  std::size_t rebuilds = 0;
};
TeamRun run_on_team(int n, std::array<int, 3> dims, int steps) {
  auto team = std::make_shared<ThreadTeam>(n);
  TeamRun out;
  const long n_particles = sheared_dense_scene(Domain{}).global_count();
  auto member = [&](int me) {
    Simulation sim = sheared_dense_scene(Domain(team, me, dims));
    long lost_or_doubled = 0;  // no early return: the other members would wait for this one
    for (int s = 0; s < steps; ++s) {
      sim.step();
      lost_or_doubled += sim.global_count() != n_particles;
    }
    EXPECT_EQ(lost_or_doubled, 0) << "steps where the team's particle count differed from " << n_particles;
    State state = gather_state(sim);
    const Measurement m = sim.measure();
    if (me == 0) out = {std::move(state), m, sim.neighbors().n_rebuilds()};
  };
  team->run(member);
  return out;
}

void compare_team_with_serial(int n, std::array<int, 3> dims) {
  Simulation serial = sheared_dense_scene(Domain{});
  serial.run(200);
  const TeamRun team = run_on_team(n, dims, 200);
  EXPECT_GT(team.rebuilds, 3u);
  test::Difference dx;
  EXPECT_TRUE(states_agree(gather_state(serial), team.state, 1e-10 * serial.cell().length().x, 6, &dx));
  const Measurement ms = serial.measure();
  if (world_rank() == 0)
    std::printf("team of %d threads, %d x %d x %d: max |state difference| after 200 steps %.2e, pressure %.12g vs %.12g\n",
                n, dims[0], dims[1], dims[2], dx.largest, ms.pressure, team.measurement.pressure);
  EXPECT_NEAR(team.measurement.pressure / ms.pressure, 1.0, 1e-10);
  EXPECT_NEAR(team.measurement.tau / ms.tau, 1.0, 1e-10);
  EXPECT_EQ(team.measurement.contacts, ms.contacts);
}

}  // namespace

TEST(ThreadTeam, TwoThreadsAlongXFollowSerialTrajectory) { compare_team_with_serial(2, {2, 1, 1}); }
// Along y the members meet across the Lees-Edwards faces too (sheared images between threads).
TEST(ThreadTeam, TwoThreadsAlongYFollowSerialTrajectory) { compare_team_with_serial(2, {1, 2, 1}); }
// Three slabs: the middle member's two neighbours are different members, and the outer two meet
// across the periodic face.
TEST(ThreadTeam, ThreeThreadsFollowSerialTrajectory) { compare_team_with_serial(3, {3, 1, 1}); }

// The same decomposition on two ranks and on two threads: the same planes, halos, messages and
// sums (a sum of two numbers does not depend on their order), so the same trajectory, bit for bit.
TEST(ThreadTeam, TwoThreadsGiveTheTrajectoryOfTwoRanks) {
  int size = 0;
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  if (size != 2) GTEST_SKIP() << "needs mpirun -np 2";
  Simulation ranks = sheared_dense_scene(Domain(MPI_COMM_WORLD, {2, 1, 1}));
  ranks.run(200);
  const State on_ranks = gather_state(ranks);
  const TeamRun team = run_on_team(2, {2, 1, 1}, 200);
  EXPECT_TRUE(states_agree(on_ranks, team.state, 0.0)) << "bitwise";
  const Measurement m = ranks.measure();
  EXPECT_EQ(team.measurement.pressure, m.pressure);
  EXPECT_EQ(team.measurement.tau, m.tau);
}

// Domain::sum_and_max_in_place on ranks: the sums taken in rank order and the maxima, every
// rank getting the same bits (the step's one reduction, Simulation::reduce_step_sums).
TEST(Parallel, SumsAndMaximaOfTheRanksInOneCall) {
  Domain dom(MPI_COMM_WORLD, {0, 0, 0});
  auto part = [](int r) { return 0.1 * (r + 1) + 1e-17 * r; };
  auto peak = [](int r) { return r == 0 ? 7.5 : static_cast<double>(r); };
  double v[3] = {part(dom.rank()), peak(dom.rank()), -peak(dom.rank())};
  dom.sum_and_max_in_place(v, 1, 2);
  double sum = part(0), largest = peak(0), largest_negated = -peak(0);
  for (int r = 1; r < dom.size(); ++r) {
    sum += part(r);
    largest = std::max(largest, peak(r));
    largest_negated = std::max(largest_negated, -peak(r));
  }
  EXPECT_EQ(v[0], sum);
  EXPECT_EQ(v[1], largest);
  EXPECT_EQ(v[2], largest_negated);
}

TEST(Parallel, TwoRanksAlongXFollowSerialTrajectory) { compare_with_serial({2, 1, 1}); }
// Along y the Lees-Edwards faces separate the two ranks: sheared images cross rank boundaries.
TEST(Parallel, TwoRanksAlongYFollowSerialTrajectory) { compare_with_serial({1, 2, 1}); }

TEST(Parallel, ContactHistoriesMigrateWithTheirParticles) {
  // A jammed frictional packing (phi 0.68) with spinning grains builds tangential springs in
  // its persistent contacts; it then drifts along +x through the rank boundaries. If a spring
  // were lost or duplicated when its particle changes rank, the forces, and within a few
  // steps the trajectory, would differ from the serial run by far more than round-off.
  const double tc = contact_time();
  auto make = [&](Domain dom) {
    Packing gas = random_packing(500, 2.0 / 3.0, 4.0 / 3.0, 1.0, 0.34, 5);
    Particles p;
    const double grow = std::cbrt(0.68 / 0.34);
    for (std::size_t i = 0; i < gas.particles.n_owned; ++i)
      p.add(gas.particles.id[i], grow * gas.particles.radius[i], 1.0, gas.particles.x[i], {10.0, 0, 0},
            {0, 0, 40.0 * ((gas.particles.id[i] % 3) - 1.0)});
    return Simulation(std::move(p), PeriodicCell(gas.box, {true, true, true}), frictional(), tc / 50, 0.1, dom);
  };
  Simulation serial = make(Domain{});
  Simulation parallel = make(Domain(MPI_COMM_WORLD, {2, 1, 1}));
  auto owned_ids = [&] {
    const Particles& q = parallel.particles();
    return std::set<std::int64_t>(q.id.begin(), q.id.begin() + q.n_owned);
  };
  const std::set<std::int64_t> before = owned_ids();
  // Drift 0.6 along x: ~15 % of the grains change rank.
  ASSERT_NO_FATAL_FAILURE(step_side_by_side(serial, parallel, 600));
  const std::set<std::int64_t> after = owned_ids();
  long moved = 0;
  for (std::int64_t id : before) moved += after.count(id) == 0;
  MPI_Allreduce(MPI_IN_PLACE, &moved, 1, MPI_LONG, MPI_SUM, MPI_COMM_WORLD);
  const Measurement ms = serial.measure();
  test::Difference diff;
  EXPECT_TRUE(states_agree(gather_state(serial), gather_state(parallel), 1e-10, 6, &diff));
  if (world_rank() == 0)
    std::printf("jammed drifting packing: %ld rank changes, %ld contacts, elastic energy %.4g, max |difference| %.2e\n",
                moved, ms.contacts, ms.elastic_energy, diff.largest);
  EXPECT_GT(moved, 50);
  EXPECT_GT(ms.contacts, 1000);  // persistent contacts carry springs through the migrations
}

TEST(Parallel, ParticleCrossingShearedFaceAndRankBoundaryArrivesOnce) {
  const Vec3 L{10, 10, 10};
  const double rate = 0.5, offset = 6.5;
  auto make = [&](Domain dom) {
    Particles p;
    // Near the top face, fast upwards: next rebuild wraps it to the bottom, x shifted by
    // -offset (into the other x half) and v_x reduced by rate * L_y.
    p.add(7, 0.5, 1.0, {2.0, 9.9, 5.0}, {0.3, 40.0, 0.0});
    p.add(8, 0.5, 1.0, {7.0, 3.0, 2.0}, {0.0, 0.0, 0.0});
    PeriodicCell cell(L, {true, true, true});
    cell.enable_lees_edwards(rate, offset);
    return Simulation(std::move(p), cell, frictional(), 1e-3, 0.05, dom);
  };
  for (std::array<int, 3> dims : {std::array<int, 3>{2, 1, 1}, std::array<int, 3>{1, 2, 1}}) {
    Simulation serial = make(Domain{});
    Simulation parallel = make(Domain(MPI_COMM_WORLD, dims));
    ASSERT_EQ(serial.global_count(), 2);
    ASSERT_NO_FATAL_FAILURE(step_side_by_side(serial, parallel, 10));
    const auto a = gather_state(serial), b = gather_state(parallel);
    ASSERT_EQ(b.size(), 2u);
    const auto& q = b.at(7);
    EXPECT_LT(q[1], 1.0) << "wrapped to the bottom";
    EXPECT_NEAR(q[3], 0.3 - rate * L.y, 1e-12) << "velocity jump";
    EXPECT_GE(q[0], 0.0);
    EXPECT_LT(q[0], L.x);
    EXPECT_GT(q[0], 4.0) << "x shifted by the offset (-6.5) at the crossing, from 2.0 into [4, 6]";
    EXPECT_LT(q[0], 6.0);
    EXPECT_TRUE(states_agree(a, b, 1e-12));
  }
}

// A dense frictional cluster filling x in [0, L/3) of a box open along x.
Simulation cluster_in_wide_box(Domain dom) {
  const double tc = contact_time();
  Packing pk = dense_scene(9);
  Particles p;
  for (std::size_t i = 0; i < pk.particles.n_owned; ++i)
    p.add(pk.particles.id[i], pk.particles.radius[i], 1.0, pk.particles.x[i], pk.particles.v[i], pk.particles.w[i]);
  const Vec3 box{3.0 * pk.box.x, pk.box.y, pk.box.z};
  return Simulation(std::move(p), PeriodicCell(box, {false, true, true}), frictional(), tc / 50, 0.1, dom);
}

TEST(Parallel, RankWithEmptySubDomainFollowsSerialTrajectory) {
  // Without balancing, rank 1's sub-box [L/2, L) holds no particle at the start (and only a
  // few ghosts' worth of space is ever reached).
  Simulation serial = cluster_in_wide_box(Domain{});
  Simulation parallel = cluster_in_wide_box(Domain(MPI_COMM_WORLD, {2, 1, 1}, /*balancing=*/false));
  long owned = static_cast<long>(parallel.particles().n_owned);
  if (world_rank() == 1) {
    EXPECT_EQ(owned, 0) << "rank 1 should start empty";
  }
  ASSERT_NO_FATAL_FAILURE(step_side_by_side(serial, parallel, 200));
  test::Difference diff;
  EXPECT_TRUE(states_agree(gather_state(serial), gather_state(parallel), 1e-10, 6, &diff));
  const Measurement ms = serial.measure(), mp = parallel.measure();
  if (world_rank() == 0)
    std::printf("empty rank: max |state difference| after 200 steps %.2e, %ld contacts\n", diff.largest, ms.contacts);
  EXPECT_EQ(mp.contacts, ms.contacts);
  EXPECT_NEAR(mp.elastic_energy / ms.elastic_energy, 1.0, 1e-10);
}

// Balancing moves the plane between the ranks to the cluster's median at the first rebuild:
// both ranks then hold half of it (not all and nothing), the trajectory is still the serial
// one, and a checkpoint read back on 2 ranks hands each rank the particles of those planes.
TEST(Parallel, BalancedPlaneSplitsAnUnevenClusterInHalvesAndSurvivesACheckpoint) {
  Simulation serial = cluster_in_wide_box(Domain{});
  Simulation parallel = cluster_in_wide_box(Domain(MPI_COMM_WORLD, {2, 1, 1}));
  const long n = serial.global_count();
  serial.step();
  parallel.step();
  const long owned = static_cast<long>(parallel.particles().n_owned);
  EXPECT_NEAR(static_cast<double>(owned), 0.5 * n, 0.02 * n) << "rank " << world_rank() << " of " << n;
  const double plane = parallel.domain().planes(0)[1];
  EXPECT_GT(plane, 0.0);
  EXPECT_LT(plane, 1.0 / 3.0) << "the plane lies inside the cluster";
  ASSERT_NO_FATAL_FAILURE(step_side_by_side(serial, parallel, 200));
  EXPECT_TRUE(states_agree(gather_state(serial), gather_state(parallel), 1e-10));

  CheckpointData d = capture_checkpoint(parallel);
  // A fresh Domain, as a restarted program makes it: equal slabs until the first rebuild.
  Simulation resumed = resume_simulation(d, frictional(), parallel.dt(), 0.1, Domain(MPI_COMM_WORLD, {2, 1, 1}));
  EXPECT_EQ(resumed.global_count(), n);
  EXPECT_EQ(static_cast<long>(resumed.particles().n_owned), static_cast<long>(parallel.particles().n_owned));
  EXPECT_TRUE(states_agree(gather_state(parallel), gather_state(resumed), 0.0)) << "bitwise";
}

// Weighted balance: rank 0 holds particles spread evenly over [0, L/2) that count 3 each, rank
// 1 as many over [L/2, L) that count 1: half the total weight lies below x = L/3, where the
// plane must go (to the histogram's resolution), not at the median L/2.
TEST(Parallel, WeightedBalancePutsThePlaneAtHalfTheTotalWeight) {
  const Vec3 box{6.0, 2.0, 2.0};
  Domain dom(MPI_COMM_WORLD, {2, 1, 1}, /*balancing=*/true, /*shared_memory_halo=*/false, /*by_time=*/true);
  EXPECT_TRUE(dom.balances_by_time());
  const int n = 3000;
  std::vector<Vec3> x;
  for (int i = 0; i < n; ++i) x.push_back({(world_rank() + (i + 0.5) / n) * 0.5 * box.x, 1.0, 1.0});
  dom.balance(x, x.size(), box, 0.5, world_rank() == 0 ? 3.0 : 1.0);
  EXPECT_NEAR(dom.planes(0)[1], 1.0 / 3.0, 1.0 / 512);
  dom.balance(x, x.size(), box, 0.5, 1.0);
  EXPECT_NEAR(dom.planes(0)[1], 0.5, 1.0 / 512) << "equal weights: the median";
}

// parallel.balance_by = "time": a rank whose measured work counts 4 times per particle (as on
// a core 4 times slower) ends up with fewer particles than the other, after a few rebuilds,
// while the run stays the serial trajectory to round-off (the planes change no physics).
TEST(Parallel, TimeBalanceGivesTheSlowerRankFewerParticles) {
  Simulation serial = sheared_dense_scene(Domain{});
  Simulation parallel = sheared_dense_scene(Domain(MPI_COMM_WORLD, {2, 1, 1}, true, true, /*by_time=*/true));
  if (world_rank() == 0) parallel.scale_measured_work(4.0);
  const long n = serial.global_count();
  ASSERT_NO_FATAL_FAILURE(step_side_by_side(serial, parallel, 300));
  EXPECT_GT(parallel.neighbors().n_rebuilds(), 4u);
  // Equal costs per particle would give rank 0 a fifth; timing noise of the two cores moves that.
  const double share = static_cast<double>(parallel.particles().n_owned) / n;
  if (world_rank() == 0) {
    EXPECT_LT(share, 0.4) << "the slower rank keeps " << share << " of the particles";
  } else {
    EXPECT_GT(share, 0.6);
  }
  test::Difference dx;
  EXPECT_TRUE(states_agree(gather_state(serial), gather_state(parallel), 1e-10 * serial.cell().length().x, 6, &dx));
  if (world_rank() == 0) std::printf("time balance: rank 0 holds %.3f of the particles, state difference %.2e\n", share, dx.largest);
}

// The halo's shared-memory mailbox delivers every message intact, round after round, with the
// sizes changing between rounds (as after a rebuild), and falls back to MPI for messages that
// do not fit its window: contents that name round, sender and position, so that a stale or
// half-written message, or one read from the wrong place, fails.
TEST(Parallel, SharedMailboxDeliversEveryRoundThroughTheWindowOrMpi) {
  const Domain dom(MPI_COMM_WORLD, {2, 1, 1});
  auto box = SharedMailbox::create(dom, 300);
  ASSERT_TRUE(box) << "mpirun -np 2 on one node: the ranks share memory";
  const int me = dom.rank(), peer = 1 - me;
  for (int round = 0; round < 400; ++round) {
    const int n_out = 50 + (round * 37 + me * 101) % 400;  // some above the 300-double window
    const int n_in = 50 + (round * 37 + peer * 101) % 400;
    std::vector<double> out(n_out), in(n_in, -1.0);
    for (int k = 0; k < n_out; ++k) out[k] = round * 1e6 + me * 1e5 + k;
    box->exchange(dom, {{peer, out.data(), n_out, 7}}, {{peer, in.data(), n_in, 7}});
    for (int k = 0; k < n_in; ++k) ASSERT_EQ(in[k], round * 1e6 + peer * 1e5 + k) << "round " << round << ", " << k;
  }
}
