// Energy balance of sheared flows (issue 8, hard cases): the change of the total energy equals
// the shear work minus the box work minus the dissipation, each measured on its own
// (tests/energy_budget.hpp), and the residual shrinks with dt. Bounds below are set from the
// measured convergence (docs/validation.md lists the numbers).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <numbers>
#include <random>
#include <vector>

#include "boundaries/stress_control.hpp"
#include "cases/packing.hpp"
#include "contact/parameter_helpers.hpp"
#include "engine/simulation.hpp"
#include "tests/contact_setups.hpp"
#include "tests/energy_budget.hpp"

using namespace rheodem;

namespace {

constexpr double kStiffness = 1e5, kDensity = 1.0;

double mean_pair_mass() { return test::pair_mass(0.5, kDensity); }
double mean_pair_contact_time() { return test::undamped_contact_time(kStiffness, mean_pair_mass()); }

ContactParams elastic_frictionless() {
  ContactParams cp;
  cp.normal.k1 = cp.normal.k2max = kStiffness;
  return cp;
}

// e = 0.804 for the mean pair (mass-scaled dashpot), k_t = 0.286 k, friction mu.
ContactParams dissipative(double mu) {
  ContactParams cp = elastic_frictionless();
  cp.damping = DampingMode::mass_scaled;
  cp.normal.gamma = dashpot_for_restitution(kStiffness, 0.804, mean_pair_mass()) / mean_pair_mass();
  cp.tangential = {0.286 * kStiffness, 0.286 * cp.normal.gamma, mu, mu};
  return cp;
}

// A periodic packing of n spheres with diameters uniform in [d_min, d_max], inserted as a gas
// at phi_gas and inflated to phi (overlapping), with thermal velocities and spins of spread
// v_th, under Lees-Edwards shear at `rate`: v = rate y e_x + fluctuation, zero fluctuation
// momentum (so the kinetic stress and energy need no mean subtracted).
Simulation sheared_packing(int n, double d_min, double d_max, double phi_gas, double phi, double v_th, double rate,
                           const ContactParams& cp, double dt, std::uint64_t seed) {
  Packing gas = random_packing(n, d_min, d_max, kDensity, phi_gas, seed);
  const double grow = std::cbrt(phi / phi_gas);
  Particles p;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, v_th);
  std::vector<Vec3> v(n);
  Vec3 momentum;
  double mass = 0;
  for (int i = 0; i < n; ++i) {
    v[i] = {g(rng), g(rng), g(rng)};
    const double m = sphere_mass(grow * gas.particles.radius[i], kDensity);
    momentum += m * v[i];
    mass += m;
  }
  for (int i = 0; i < n; ++i) {
    Vec3 vi = v[i] - (1.0 / mass) * momentum;
    vi.x += rate * gas.particles.x[i].y;
    p.add(gas.particles.id[i], grow * gas.particles.radius[i], kDensity, gas.particles.x[i], vi,
          {g(rng), g(rng), g(rng)});
  }
  PeriodicCell cell(gas.box, {true, true, true});
  cell.enable_lees_edwards(rate);
  Simulation sim(std::move(p), cell, cp, dt, 0.2);
  sim.set_streaming_profile(rate);
  return sim;
}

struct Balance {
  EnergyParts parts;
  double e0 = 0, worst_residual = 0, mismatch = 0;
  // |E(t) - E(t0) - budget| over the run, relative to the energy that went through the budget.
  double relative() const {
    return worst_residual / (std::abs(parts.shear_work) + std::abs(parts.box_work) + parts.dissipation() +
                             parts.spring_update);
  }
};

// Runs `steps` steps, the budget from step 2, the residual checked every `check` steps.
Balance run_balance(Simulation& sim, long steps, long check) {
  auto budget = std::make_shared<EnergyBudget>(2);
  sim.add_observer(budget);
  sim.initialise();
  Balance b;
  for (long s = 0; s < steps; s += check) {
    sim.run(std::min(check, steps - s));
    if (budget->started(sim)) b.worst_residual = std::max(b.worst_residual, std::abs(budget->residual(sim)));
  }
  b.parts = budget->parts();
  b.e0 = budget->initial_energy();
  b.mismatch = budget->max_force_mismatch();
  return b;
}

void print(const char* name, double dt_over_tc, const Balance& b) {
  const EnergyParts& p = b.parts;
  std::printf("[%s] dt = t_c/%.0f: E0 %.4g, shear work %.4g, box work %.4g, dashpot %.4g, sliding %.4g, "
              "opened %.3g, spring update %.4g; max |residual| %.3e = %.3e of the throughput (force mismatch %.1e)\n",
              name, 1 / dt_over_tc, b.e0, p.shear_work, p.box_work, p.dashpot, p.sliding, p.opened, p.spring_update,
              b.worst_residual, b.relative(), b.mismatch);
}

// Over dt = t_c/25, /50, /100: the residual falls at least 2.5x per halving (second order: 4x);
// the spring update's numerical loss halves (first order) and stays a few % of the dissipation
// at the default t_c/50.
void expect_spring_update_first_order(const std::vector<Balance>& runs) {
  for (std::size_t k = 1; k < runs.size(); ++k) {
    const double ratio = runs[k - 1].parts.spring_update / runs[k].parts.spring_update;
    EXPECT_GT(ratio, 1.6) << k;
    EXPECT_LT(ratio, 2.4) << k;
  }
  EXPECT_LT(runs[1].parts.spring_update, 0.05 * runs[1].parts.dissipation());
}

void expect_converges(const std::vector<Balance>& runs) {
  for (std::size_t k = 1; k < runs.size(); ++k) EXPECT_LT(runs[k].relative(), runs[k - 1].relative() / 2.5) << k;
  expect_spring_update_first_order(runs);
}

}  // namespace

// (a) e = 1, mu = 0, constant volume: no dissipation, E(t) - E(0) = shear work alone.
TEST(EnergyBalance, ElasticFrictionlessShearWorkEqualsEnergyGain) {
  const double tc = mean_pair_contact_time(), duration = 40 * tc, rate = 10.0;
  std::vector<double> rel;
  for (double f : {1.0 / 20, 1.0 / 40, 1.0 / 80}) {
    // A gas (phi = 0.35) at strain rate 10: the shear velocity across a particle is 10 times
    // the thermal speed, so the shear heats it (no dissipation) far beyond its initial energy.
    Simulation sim = sheared_packing(400, 2.0 / 3.0, 4.0 / 3.0, 0.35, 0.35, 1.0, rate, elastic_frictionless(), f * tc, 3);
    const long steps = std::lround(duration / (f * tc));
    const Balance b = run_balance(sim, steps, steps / 20);
    print("e = 1, mu = 0", f, b);
    rel.push_back(b.relative());
    EXPECT_LT(b.mismatch, 1e-12);
    EXPECT_GT(b.parts.shear_work, 10 * b.e0);  // the energy grows tens of times: a balance of the work
    // Nothing dissipates: the energy gained is the shear work alone, measured from the energy
    // itself and not through the budget's dissipation terms (which vanish with gamma = mu = 0
    // by construction, so asserting their sum is zero could not fail).
    const double gain = EnergyBudget::total_energy(sim) - b.e0;
    EXPECT_NEAR(gain / b.parts.shear_work, 1.0, 0.3 * f * f) << "dt = t_c/" << 1 / f;
    // Second order (velocity Verlet): measured 0.15, 0.13, 0.075 (dt/t_c)^2 of the work.
    EXPECT_LT(b.relative(), 0.3 * f * f) << "dt = t_c/" << 1 / f;
  }
  EXPECT_LT(rel[1], rel[0] / 2.5);  // ideally 4x per halving of dt
  EXPECT_LT(rel[2], rel[1] / 2.5);
}

// (b) e = 0.804, mu = 0.5, w = 3, constant volume: E(t) - E(0) = shear work - dissipation.
TEST(EnergyBalance, DissipativeFrictionalShearClosesWithMeasuredDissipation) {
  const double tc = mean_pair_contact_time(), duration = 100 * tc, rate = 2.0;
  std::vector<Balance> runs;
  for (double f : {1.0 / 25, 1.0 / 50, 1.0 / 100}) {
    // Inflated from a gas to phi = 0.62: it relaxes its overlaps and flows, both dissipating.
    Simulation sim = sheared_packing(400, 0.5, 1.5, 0.35, 0.62, 1.0, rate, dissipative(0.5), f * tc, 7);
    const long steps = std::lround(duration / (f * tc));
    const Balance b = run_balance(sim, steps, steps / 20);
    print("w = 3, e = 0.804, mu = 0.5", f, b);
    runs.push_back(b);
    EXPECT_LT(b.mismatch, 1e-12);
    EXPECT_GT(b.parts.sliding, 0.2 * b.parts.dissipation());  // friction matters, not only the dashpots
    // Second order: measured 0.81, 0.80, 0.78 (dt/t_c)^2 of the energy through the budget.
    EXPECT_LT(b.relative(), 1.6 * f * f) << "dt = t_c/" << 1 / f;
  }
  expect_converges(runs);
}

// (b) a loose gas (phi = 0.30, w = 3, e = 0.804, mu = 0.5) sheared at I = 0.5 under sigma_yy
// control at p* = 0.1 from step 0: compressed by the box (box work < 0) into a collisional
// flow with large overlaps. E(t) - E(0) = shear work - box work - dissipation.
TEST(EnergyBalance, GasUnderShearAndStressControlClosesWithBoxWork) {
  const double tc = mean_pair_contact_time(), P = 0.1 * kStiffness, rate = 0.5 * std::sqrt(P / kDensity);
  std::vector<Balance> runs;
  for (double f : {1.0 / 25, 1.0 / 50, 1.0 / 100}) {
    const double dt = f * tc;
    Simulation sim = sheared_packing(400, 0.5, 1.5, 0.30, 0.30, 1.0, rate, dissipative(0.5), dt, 11);
    sim.add_control(std::make_unique<StressControl>(test::shear_stress_control(P, rate, kStiffness, 1, tc),
                                                    StressControl::Mode::yy));
    const double phi0 = sim.measure_stress().volume_fraction;
    const long steps = std::lround(4.0 / (rate * dt));  // strain 4
    const Balance b = run_balance(sim, steps, steps / 20);
    print("gas, I = 0.5, p* = 0.1", f, b);
    const double phi1 = sim.measure_stress().volume_fraction;
    std::printf("  phi %.3f -> %.3f, sigma_yy/P %.3f\n", phi0, phi1, sim.measure_stress().stress.m[1][1] / P);
    runs.push_back(b);
    EXPECT_LT(b.mismatch, 1e-12);
    EXPECT_GT(phi1, 0.7);                                    // compressed into a dense flow ...
    EXPECT_LT(b.parts.box_work, -0.1 * b.parts.shear_work);  // ... by the box: work done on the grains
    // The box work's trapezoid rule sees the stress before and after the step, not at the remap
    // (after the drift): first order. Measured 0.039, 0.022, 0.015 (dt/t_c) of the throughput.
    EXPECT_LT(b.relative(), 0.08 * f) << "dt = t_c/" << 1 / f;
  }
  EXPECT_LT(runs[2].relative(), runs[0].relative() / 4);  // at least first order over 4x in dt
  expect_spring_update_first_order(runs);
}
