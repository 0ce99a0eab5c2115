// Conservation laws of the integrator and the periodic/Lees-Edwards machinery.
#include <gtest/gtest.h>
#ifdef _OPENMP
#include <omp.h>
#endif

#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>

#include "cases/packing.hpp"
#include "contact/parameter_helpers.hpp"
#include "engine/simulation.hpp"
#include "tests/expect_agree.hpp"

using namespace rheodem;

namespace {

constexpr double kStiffness = 1e5, kDensity = 1.0;

double mean_pair_contact_time() {
  const double meff = 0.5 * sphere_mass(0.5, kDensity);
  return std::numbers::pi * std::sqrt(meff / kStiffness);
}

// A dense, overlapping, agitated periodic packing of N polydisperse spheres (d = 1, w = 2).
Simulation dense_packing(double dt, const ContactParams& cp, std::uint64_t seed = 3, int n = 400) {
  Packing gas = random_packing(n, 2.0 / 3.0, 4.0 / 3.0, kDensity, 0.35, seed);
  const double grow = std::cbrt(0.60 / 0.35);  // inflate radii: phi 0.35 -> 0.60, many overlaps
  Particles p;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  for (std::size_t i = 0; i < gas.particles.n_owned; ++i)
    p.add(gas.particles.id[i], grow * gas.particles.radius[i], kDensity, gas.particles.x[i],
          {g(rng), g(rng), g(rng)}, {g(rng), g(rng), g(rng)});
  return Simulation(std::move(p), PeriodicCell(gas.box, {true, true, true}), cp, dt, 0.1);
}

ContactParams elastic_frictionless() {
  ContactParams cp;
  cp.normal.k1 = cp.normal.k2max = kStiffness;
  return cp;
}

double total_energy(const Simulation& sim) {
  const Measurement m = sim.measure();
  return m.kinetic_energy + m.rotational_energy + m.elastic_energy;
}


// Largest relative deviation of the total energy from its initial value over `duration`.
double energy_drift(double dt_over_tc, double duration_tc) {
  const double tc = mean_pair_contact_time();
  Simulation sim = dense_packing(dt_over_tc * tc, elastic_frictionless());
  sim.initialise();
  const double e0 = total_energy(sim);
  double worst = 0;
  const long steps = std::lround(duration_tc / dt_over_tc);
  for (long s = 0; s < steps; ++s) {
    sim.step();
    if (s % 10 == 0) worst = std::max(worst, std::abs(total_energy(sim) / e0 - 1.0));
  }
  return worst;
}

}  // namespace

TEST(Energy, ConservedForElasticFrictionlessDensePacking) {
  // Velocity Verlet: energy error O(dt^2), bounded (no secular drift) for e = 1, mu = 0.
  const double drift20 = energy_drift(1.0 / 20, 40), drift40 = energy_drift(1.0 / 40, 40),
               drift80 = energy_drift(1.0 / 80, 40);
  std::printf("max |E/E0 - 1| over 40 t_c: dt=t_c/20 %.3e, t_c/40 %.3e, t_c/80 %.3e\n", drift20, drift40, drift80);
  EXPECT_LT(drift40, drift20 / 2.5);  // second order: ideally 4x per halving
  EXPECT_LT(drift80, drift40 / 2.5);
  EXPECT_LT(drift40, 1e-3);
}

TEST(Energy, DissipativeContactsOnlyLoseEnergy) {
  ContactParams cp = elastic_frictionless();
  const double meff = 0.5 * sphere_mass(0.5, kDensity);
  cp.normal.gamma = dashpot_for_restitution(kStiffness, 0.8, meff);
  cp.tangential = {0.286 * kStiffness, 0.286 * cp.normal.gamma, 0.5, 0.5};
  Simulation sim = dense_packing(mean_pair_contact_time() / 50, cp);
  sim.initialise();
  double e_prev = total_energy(sim);
  const double e0 = e_prev;
  for (int chunk = 0; chunk < 20; ++chunk) {
    sim.run(100);
    const double e = total_energy(sim);
    EXPECT_LT(e, e_prev * (1 + 1e-3)) << "chunk " << chunk;  // allow the O(dt^2) wobble only
    e_prev = e;
  }
  EXPECT_LT(e_prev, 0.5 * e0);
}

TEST(LeesEdwards, FluctuationMomentumConservedInShear) {
  // Without stress control, sum m (v - gamma_dot y e_x) is conserved (P_y = 0 initially):
  // image pairs obey Newton's third law and a face crossing keeps the fluctuation velocity.
  ContactParams cp = elastic_frictionless();
  const double meff = 0.5 * sphere_mass(0.5, kDensity);
  cp.normal.gamma = dashpot_for_restitution(kStiffness, 0.8, meff);
  cp.tangential = {0.286 * kStiffness, 0.286 * cp.normal.gamma, 0.3, 0.3};
  Simulation sim = dense_packing(mean_pair_contact_time() / 50, cp, 9);
  Particles& p = sim.particles();
  Vec3 mean;
  double mass = 0;
  for (std::size_t i = 0; i < p.n_owned; ++i) { mean += p.mass[i] * p.v[i]; mass += p.mass[i]; }
  for (std::size_t i = 0; i < p.n_owned; ++i) p.v[i] -= (1.0 / mass) * mean;  // P = 0
  const double rate = 2.0;
  for (std::size_t i = 0; i < p.n_owned; ++i) p.v[i].x += rate * p.x[i].y;
  sim.cell().enable_lees_edwards(rate);
  auto fluct_momentum = [&] {
    Vec3 m;
    for (std::size_t i = 0; i < p.n_owned; ++i) m += p.mass[i] * (p.v[i] - Vec3{rate * p.x[i].y, 0, 0});
    return m;
  };
  const Vec3 m0 = fluct_momentum();
  double scale = 0;
  for (std::size_t i = 0; i < p.n_owned; ++i) scale += p.mass[i] * norm(p.v[i]);
  sim.run(3000);
  const Vec3 m1 = fluct_momentum();
  EXPECT_LT(norm(m1 - m0), 1e-11 * scale) << "rebuilds: " << sim.neighbors().n_rebuilds();
  EXPECT_GT(sim.neighbors().n_rebuilds(), 5u);
}

// Inside run() a step that no observer reads defers its final half kick to the next step's kick
// and drift (Simulation::advance). The trajectory must be bitwise the one of single step() calls,
// which never defer, and an observer must see completed velocities on the steps it observes.
TEST(Determinism, DeferredFinalKickGivesTheSameTrajectory) {
  ContactParams cp = elastic_frictionless();
  const double meff = 0.5 * sphere_mass(0.5, kDensity);
  cp.normal.gamma = dashpot_for_restitution(kStiffness, 0.8, meff);
  cp.tangential = {0.286 * kStiffness, 0.286 * cp.normal.gamma, 0.3, 0.3};
  struct KineticEnergy : Observer {
    std::vector<double> seen;
    void observe(const Simulation& sim) override {
      const Particles& p = sim.particles();
      double e = 0;
      for (std::size_t i = 0; i < p.n_owned; ++i) e += p.mass[i] * norm2(p.v[i]) + norm2(p.w[i]) / p.inv_inertia[i];
      seen.push_back(e);
    }
    bool wants_stress() const override { return false; }
  };
  auto run_with = [&](bool single_steps, bool predictor) {
    Simulation sim = dense_packing(mean_pair_contact_time() / 50, cp, 13);
    sim.set_velocity_predictor(predictor);
    sim.cell().enable_lees_edwards(1.0);
    auto energy = std::make_shared<KineticEnergy>();
    energy->interval = 7;
    sim.add_observer(energy);
    if (single_steps)
      for (int s = 0; s < 300; ++s) sim.step();
    else
      sim.run(300);
    return std::pair{sim.particles(), energy->seen};
  };
  for (bool predictor : {true, false}) {
    const auto [stepped, seen_stepped] = run_with(true, predictor);
    const auto [run, seen_run] = run_with(false, predictor);
    ASSERT_EQ(stepped.n_owned, run.n_owned);
    for (std::size_t i = 0; i < run.n_owned; ++i)
      for (int d = 0; d < 3; ++d) {
        ASSERT_EQ(stepped.x[i][d], run.x[i][d]) << "predictor " << predictor << ", particle " << i;
        ASSERT_EQ(stepped.v[i][d], run.v[i][d]) << "predictor " << predictor << ", particle " << i;
        ASSERT_EQ(stepped.w[i][d], run.w[i][d]) << "predictor " << predictor << ", particle " << i;
      }
    ASSERT_EQ(seen_stepped.size(), 300u / 7);
    EXPECT_EQ(seen_stepped, seen_run) << "predictor " << predictor;
  }
}

#ifdef _OPENMP
// Two and three threads take the chunked path (contact/contact_forces.hpp): particles near the
// chunk boundaries and ghosts seen from two chunks receive listed contributions, the others
// direct adds. Three chunks also give particles touched by three chunks.
TEST(Determinism, BitwiseEqualForOneTwoAndThreeThreads) {
  ContactParams cp = elastic_frictionless();
  const double meff = 0.5 * sphere_mass(0.5, kDensity);
  cp.normal.gamma = dashpot_for_restitution(kStiffness, 0.8, meff);
  cp.tangential = {0.286 * kStiffness, 0.286 * cp.normal.gamma, 0.3, 0.3};
  auto run_with = [&](int threads) {
    omp_set_num_threads(threads);
    Simulation sim = dense_packing(mean_pair_contact_time() / 50, cp, 13);
    sim.cell().enable_lees_edwards(1.0);
    sim.run(500);
    return sim.particles();
  };
  const int saved = omp_get_max_threads();
  const Particles one = run_with(1);
  for (int threads : {2, 3}) {
    ASSERT_TRUE(test::same_motion_bits(one, run_with(threads))) << threads << " threads";
  }
  omp_set_num_threads(saved);
}
#endif
