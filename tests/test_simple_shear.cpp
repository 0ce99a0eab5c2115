// Simple shear under stress control: the StressControl step response, the linear velocity
// profile of steady shear (no shear band), the steady-state detector and block averaging on
// synthetic series, and a short end-to-end scene. Measured values are printed so they can be
// quoted; bounds carry a note on where they come from.
#include <gtest/gtest.h>

#ifdef _OPENMP
#include <omp.h>
#endif

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "analysis/series/statistics.hpp"
#include "analysis/series/time_series.hpp"
#include "boundaries/stress_control.hpp"
#include "cases/packing.hpp"
#include "cases/simple_shear/simple_shear.hpp"
#include "contact/parameter_helpers.hpp"
#include "core/config.hpp"
#include "cases/scene_config.hpp"
#include "engine/simulation.hpp"
#include "tests/contact_setups.hpp"
#include "tests/expect_agree.hpp"

using namespace rheodem;

namespace {

double wall_seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// Dimensionless units: mean diameter d = 1 (w = 2: d uniform in [2/3, 4/3]), rho = 1, k = 1e5;
// the scene's dimensionless state: p* = 0.01, I = 0.01, e = 0.804, mu_p = 0.01, dt = t_c / 50.
constexpr double kD = 1.0, kRho = 1.0, kK = 1e5, kPStar = 0.01, kI = 0.01;
constexpr double kP = kPStar * kK / kD;  // target sigma_yy

struct Units {
  double tc = 0, dt = 0, rate = 0;
  long steps_per_strain = 0;
};

const Units& units() {
  static const Units u = [] {
    Units r;
    const double meff = 0.5 * sphere_mass(0.5 * kD, kRho);
    r.tc = contact_duration(kK, dashpot_for_restitution(kK, 0.804, meff), meff);
    r.dt = r.tc / 50;
    r.rate = kI * std::sqrt(kP / kRho) / kD;  // I = gamma_dot d / sqrt(p / rho)
    r.steps_per_strain = std::lround(1.0 / (r.rate * r.dt));
    return r;
  }();
  return u;
}

ContactParams contact_params() { return test::linear_contact(kK, 0.804, test::pair_mass(0.5 * kD, kRho), 0.01); }

StressControlParams control_params(double target, double gain, double max_rate) {
  StressControlParams c;
  c.target = target;
  c.gain_p = gain;
  c.max_rate = max_rate;
  c.stiffness = kK;
  c.diameter = kD;
  c.contact_time = units().tc;
  return c;
}

// 400 spheres inserted at phi = 0.35 and compressed isotropically (StressControl isotropic,
// as in the scene's preparation) to p = kP until quiet. Computed once, shared by the tests.
struct Prepared {
  Particles particles;  // owned particles only, no contact histories
  Vec3 box;
  long steps = 0;
};

const Prepared& prepared() {
  static const Prepared prep = [] {
    const Units& u = units();
    Packing gas = random_packing(400, 2.0 / 3.0, 4.0 / 3.0, kRho, 0.35, 7);
    Simulation sim(std::move(gas.particles), PeriodicCell(gas.box, {true, true, true}), contact_params(), u.dt,
                   0.1 * kD);
    sim.add_control(std::make_unique<StressControl>(control_params(kP, 0.2, 0.05 / u.tc),
                                                    StressControl::Mode::isotropic));
    Prepared out;
    int quiet = 0;
    while (out.steps < 100000 && quiet < 4) {
      sim.run(500);
      out.steps += 500;
      const Measurement m = sim.measure_stress();
      const bool at_target = std::abs(m.pressure / kP - 1) < 0.02;
      const bool calm = m.kinetic_stress.trace() / 3 < 0.01 * kP;
      quiet = at_target && calm ? quiet + 1 : 0;
    }
    const Particles& q = sim.particles();
    for (std::size_t i = 0; i < q.n_owned; ++i) out.particles.add(q.id[i], q.radius[i], kRho, q.x[i], q.v[i], q.w[i]);
    out.box = sim.cell().length();
    const Measurement m = sim.measure_stress();
    std::printf("prepared: %zu spheres, %ld compression steps, p/P = %.4f, phi = %.4f, C = %.2f\n",
                q.n_owned, out.steps, m.pressure / kP, m.volume_fraction, m.coordination);
    return out;
  }();
  return prep;
}

// A Lees-Edwards simulation of the prepared packing with the affine profile
// v_x = gamma_dot (y - L_y/2) started (as the scene does), no controls yet.
std::unique_ptr<Simulation> sheared_simulation() {
  const Units& u = units();
  const Prepared& prep = prepared();
  PeriodicCell cell(prep.box, {true, true, true});
  cell.enable_lees_edwards(u.rate);
  auto sim = std::make_unique<Simulation>(prep.particles, cell, contact_params(), u.dt, 0.1 * kD);
  Particles& p = sim->particles();
  const double y0 = 0.5 * prep.box.y;
  for (std::size_t i = 0; i < p.n_owned; ++i) p.v[i].x += u.rate * (p.x[i].y - y0);
  sim->set_streaming_profile(u.rate);
  return sim;
}

// Trailing running mean over `w` samples (NaN until w samples exist).
std::vector<double> running_mean(const std::vector<double>& x, std::size_t w) {
  std::vector<double> r(x.size(), NAN);
  double acc = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    acc += x[i];
    if (i >= w) acc -= x[i - w];
    if (i + 1 >= w) r[i] = acc / static_cast<double>(w);
  }
  return r;
}

double mean_of(const std::vector<double>& x, std::size_t a, std::size_t b) {
  double s = 0;
  for (std::size_t i = a; i < b; ++i) s += x[i];
  return s / static_cast<double>(b - a);
}

}  // namespace

// A stress control reads the stress every step; the kinetic part then comes from sums that the
// kick-and-drift pass makes on the way (Simulation::stress_tensor), not from a pass of its own.
// Those sums must give measure_stress()'s stress at the point where the controls act: a probe
// control, before and after the stress control (which remaps L_y and so the velocities), with
// and without the velocity predictor, in steady shear of the prepared packing.
TEST(SimpleShear, StressFromTheKickPassIsTheMeasuredStress) {
  struct Probe : BoundaryControl {
    double worst = 0;
    long fused = 0, steps = 0;
    void apply(Simulation& sim, double) override {
      ++steps;
      if (sim.kinetic_sums_current()) ++fused;
      const Mat3 a = sim.stress_tensor(), b = sim.measure_stress().stress;
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) worst = std::max(worst, std::abs(a.m[i][j] - b.m[i][j]) / kP);
    }
    bool needs_stress_every_step() const override { return true; }
  };
  const Units& u = units();
  for (bool predictor : {true, false}) {
    auto sim = sheared_simulation();
    sim->set_velocity_predictor(predictor);
    auto before = std::make_unique<Probe>(), after = std::make_unique<Probe>();
    Probe *first = before.get(), *second = after.get();
    sim->add_control(std::move(before));
    sim->add_control(std::make_unique<StressControl>(control_params(kP, 0.2, 0.1 * u.rate), StressControl::Mode::yy));
    sim->add_control(std::move(after));
    sim->run(400);
    // Round-off of sums of ~400 terms of the kinetic and contact stress (~kP): 1e-12 of kP.
    EXPECT_LT(first->worst, 1e-12) << "predictor " << predictor;
    EXPECT_LT(second->worst, 1e-12) << "predictor " << predictor;
    // Before the remap the sums are current at every step; after it they are not, and the
    // measured stress is used.
    EXPECT_EQ(first->fused, first->steps) << "predictor " << predictor;
    EXPECT_EQ(second->fused, 0) << "predictor " << predictor;
  }
}

#ifdef _OPENMP
// Under stress control the kinetic sums are made per block of the thread split and added in
// block order: the controlled box, and so the whole trajectory, bitwise the same for one, two
// and three threads.
TEST(SimpleShear, StressControlledShearIsBitwiseTheSameForOneTwoAndThreeThreads) {
  const Units& u = units();
  auto run_with = [&](int threads) {
    omp_set_num_threads(threads);
    auto sim = sheared_simulation();
    sim->add_control(std::make_unique<StressControl>(control_params(kP, 0.2, 0.1 * u.rate), StressControl::Mode::yy));
    sim->run(300);
    return std::pair{sim->particles(), sim->cell().length().y};
  };
  const int saved = omp_get_max_threads();
  const auto [one, ly_one] = run_with(1);
  for (int threads : {2, 3}) {
    const auto [many, ly_many] = run_with(threads);
    EXPECT_EQ(ly_one, ly_many) << threads << " threads";
    EXPECT_TRUE(test::same_motion_bits(one, many)) << threads << " threads";
  }
  omp_set_num_threads(saved);
}
#endif

// A box change inside a step (from a control, as the stress control makes it) shifts every
// particle's x velocity by gamma_dot times its change of y, so the velocity fluctuations are
// kept; with the velocity predictor this must reach the integrator's half-step velocity, not
// only the prediction the dashpots see. Free spheres (no contacts, no gravity) in a
// Lees-Edwards box: their velocities are constant but for the remap.
TEST(SimpleShear, RemapInsideAStepKeepsVelocityFluctuations) {
  struct RemapAt : BoundaryControl {
    long step;
    double factor;
    RemapAt(long s, double f) : step(s), factor(f) {}
    void apply(Simulation& sim, double) override {
      if (sim.step_count() == step) sim.remap_length(1, sim.cell().length().y * factor);
    }
  };
  const double rate = 0.5, factor = 1.01;
  for (bool predictor : {true, false}) {
    Particles p;
    const std::vector<double> ys{2.0, 5.0, 8.0};
    for (std::size_t k = 0; k < ys.size(); ++k)
      p.add(static_cast<std::int64_t>(k), 0.5, 1.0, {1.0 + 3.0 * k, ys[k], 5.0}, {0.01 * k, 0, 0.02});
    PeriodicCell cell({10, 10, 10}, {true, true, true});
    cell.enable_lees_edwards(rate);
    Simulation sim(std::move(p), cell, contact_params(), 1e-3, 0.1);
    sim.set_velocity_predictor(predictor);
    sim.set_streaming_profile(rate);
    sim.add_control(std::make_unique<RemapAt>(5, factor));
    sim.run(10);  // deferred final kicks between the steps, one at the end
    const Particles& q = sim.particles();
    for (std::size_t i = 0; i < q.n_owned; ++i) {
      const std::size_t k = static_cast<std::size_t>(q.id[i]);
      const double expected = 0.01 * k + rate * (ys[k] * factor - ys[k]);
      EXPECT_NEAR(q.v[i].x, expected, 1e-12) << "predictor " << predictor << ", sphere " << k;
      EXPECT_NEAR(q.x[i].y, ys[k] * factor, 1e-12);
    }
  }
}

// The integration scheme changes between runs only: a control that switches the predictor off
// inside a step (while v holds the prediction and v_half the state) gets an error, not a
// silently wrong final kick; between runs the switch works.
TEST(SimpleShear, PredictorSwitchesOnlyBetweenRuns) {
  struct SwitchOff : BoundaryControl {
    void apply(Simulation& sim, double) override { sim.set_velocity_predictor(false); }
  };
  Particles p;
  p.add(0, 0.5, 1.0, {5, 5, 5}, {0.1, 0, 0});
  Simulation sim(std::move(p), PeriodicCell({10, 10, 10}, {true, true, true}), contact_params(), 1e-3, 0.1);
  sim.run(3);
  sim.add_control(std::make_unique<SwitchOff>());
  EXPECT_THROW(sim.run(3), std::logic_error);
  Particles q;
  q.add(0, 0.5, 1.0, {5, 5, 5}, {0.1, 0, 0});
  Simulation between(std::move(q), PeriodicCell({10, 10, 10}, {true, true, true}), contact_params(), 1e-3, 0.1);
  between.run(3);
  between.set_velocity_predictor(false);
  between.run(3);
  EXPECT_NEAR(between.particles().x[0].x, 5 + 0.1 * 6e-3, 1e-12);
}

// ------------------------------------------------------------------------------------------
// 1. Stress control: sigma_yy held at P in steady shear, then a step of the target to 2P.
// ------------------------------------------------------------------------------------------
namespace {

// The response of sigma_yy to a step of the target from P to 2P after strain 0.4 of shear at P.
struct StepResponse {
  double pre_mean = 0, pre_band = 0;  // mean over strain 0.15-0.4 and max |running mean - P|
  std::size_t settle = 0;             // steps until the running mean reaches 95 % of the step
  double settle_strain = 0, overshoot = 0, worst_after_settle = 0;  // the last two of the step
  double post_mean = 0;               // mean over the last strain 0.2
  double integral = 0;                // the controller's integral of the error at the end
  double seconds = 0;
};

StepResponse stress_step_response(const StressControlParams& params) {
  const double t_start = wall_seconds();
  const Units& u = units();
  auto sim = sheared_simulation();
  auto control = std::make_unique<StressControl>(params, StressControl::Mode::yy);
  StressControl* handle = control.get();
  sim->add_control(std::move(control));

  std::vector<double> syy;
  auto advance = [&](double strain) {
    const long n = std::lround(strain * u.steps_per_strain);
    for (long s = 0; s < n; ++s) {
      sim->step();
      syy.push_back(sim->measure_stress().stress.m[1][1]);
    }
  };
  advance(0.4);  // start-up transient of the shear (strain ~0.1), then hold at P
  const std::size_t n_pre = syy.size();
  handle->set_target(2 * kP);
  advance(0.4);
  const std::size_t n_all = syy.size();

  // Running mean over 300 steps (~6 t_c): removes contact-scale noise, keeps the controller's
  // response (its relaxation time is tens of t_c).
  const std::size_t w = 300;
  const std::vector<double> rm = running_mean(syy, w);
  const double step = kP;  // 2P - P
  StepResponse r;
  const std::size_t pre_from = n_pre * 3 / 8;  // strain 0.15-0.4
  r.pre_mean = mean_of(syy, pre_from, n_pre);
  for (std::size_t i = pre_from; i < n_pre; ++i) r.pre_band = std::max(r.pre_band, std::abs(rm[i] - kP));
  // Settling: the first time the running mean (of post-step samples only) reaches 95% of the step.
  r.settle = n_all;
  for (std::size_t i = n_pre + w - 1; i < n_all; ++i)
    if (rm[i] >= kP + 0.95 * step) { r.settle = i + 1 - n_pre; break; }
  r.overshoot = -INFINITY;
  for (std::size_t i = n_pre + w - 1; i < n_all; ++i) {
    r.overshoot = std::max(r.overshoot, (rm[i] - 2 * kP) / step);
    if (i + 1 - n_pre >= r.settle) r.worst_after_settle = std::max(r.worst_after_settle, std::abs(rm[i] - 2 * kP) / step);
  }
  r.post_mean = mean_of(syy, n_pre + (n_all - n_pre) / 2, n_all);  // last strain 0.2
  r.settle_strain = static_cast<double>(r.settle) / u.steps_per_strain;
  r.integral = handle->integral();
  r.seconds = wall_seconds() - t_start;
  std::printf("stress control step P -> 2P (N = 400, gain_p = %g, gain_i = %g, I = %.3g, p* = %.3g):\n", params.gain_p,
              params.gain_i, kI, kPStar);
  std::printf("  before: <sigma_yy>/P = %.4f (strain 0.15-0.4), running-mean band |rm/P - 1| <= %.3f\n",
              r.pre_mean / kP, r.pre_band / kP);
  std::printf("  after:  settling (95%% of step) %zu steps = strain %.3f = %.0f t_c; overshoot of the %zu-step running "
              "mean %.3f of the step; max |rm - 2P| after settling %.3f of the step\n",
              r.settle, r.settle_strain, r.settle * u.dt / u.tc, w, r.overshoot, r.worst_after_settle);
  std::printf("  after:  <sigma_yy>/(2P) = %.4f over the last strain 0.2; L_y = %.4f (prepared %.4f); integral %.4g; "
              "%.1f s\n", r.post_mean / (2 * kP), sim->cell().length().y, prepared().box.y, r.integral, r.seconds);
  return r;
}

}  // namespace

TEST(SimpleShear, StressControlStepResponse) {
  // gain 0.4: near the top of the configurable range (0, 0.5]; no rate clamp, so the step
  // response is the proportional law's own (with max_rate = 0.1 gamma_dot, the scene's default,
  // the response is a slew-limited ramp over a strain ~0.3 instead).
  const StepResponse r = stress_step_response(control_params(kP, 0.4, 0.0));
  // P-control of an integrating plant (the box length) has no steady-state error: the mean
  // must sit at the target up to the noise of a 400-sphere system. Over five packings the
  // mean over strain 0.15-0.2 deviated by up to 2.4% at P and 0.7% at 2P.
  EXPECT_NEAR(r.pre_mean / kP, 1.0, 0.04);
  EXPECT_NEAR(r.post_mean / (2 * kP), 1.0, 0.03);
  // Measured 0.03-0.07 strain (20-45 t_c) over five packings; the scene's defaults (gain 0.02,
  // max_rate 0.1 gamma_dot) take ~0.5 and a clamp-limited ramp ~0.3.
  EXPECT_LT(r.settle_strain, 0.15);
  // Measured overshoot 0.02-0.05 of the step; after settling the running mean wanders by up to
  // 0.10 of the step (5% of 2P: contact-scale and structural noise of 400 spheres). An
  // underdamped controller rings above 20% (adding gain_i = 0.05 gives an overshoot of 0.23).
  EXPECT_LT(r.overshoot, 0.2);
  EXPECT_LT(r.worst_after_settle, 0.2);
}

// The integral term (stress_control.integral_gain, configurable up to 0.1) with the same
// proportional gain: the PI controller still settles on the target, and the integral acts,
// which the proportional law alone cannot show: the error area it carries past the step makes
// the response overshoot (0.23 of the step at gain_i = 0.05, against 0.02-0.05 without).
TEST(SimpleShear, StressControlWithIntegralGainSettlesOnTheTarget) {
  StressControlParams params = control_params(kP, 0.4, 0.0);
  params.gain_i = 0.05;
  const StepResponse r = stress_step_response(params);
  EXPECT_NEAR(r.pre_mean / kP, 1.0, 0.04);
  EXPECT_NEAR(r.post_mean / (2 * kP), 1.0, 0.03);
  EXPECT_LT(r.settle_strain, 0.15);
  EXPECT_GT(r.overshoot, 0.1) << "the integral term did not act";
  EXPECT_LT(r.overshoot, 0.4);
  EXPECT_LT(r.worst_after_settle, 0.4) << "after settling the running mean must stay near 2P";
}

// ------------------------------------------------------------------------------------------
// 2. Steady shear at I = 0.01: the mean velocity profile is linear with the imposed rate.
// ------------------------------------------------------------------------------------------
TEST(SimpleShear, LinearVelocityProfile) {
  const double t_start = wall_seconds();
  const Units& u = units();
  auto sim = sheared_simulation();
  sim->add_control(std::make_unique<StressControl>(control_params(kP, 0.4, 0.0), StressControl::Mode::yy));
  sim->run(std::lround(0.3 * u.steps_per_strain));  // start-up transient

  // Fluctuation u_i = v_x - gamma_dot y_i is unchanged when a particle crosses a Lees-Edwards
  // face (v_x and y jump together), so bin it by the wrapped y; the mean profile in slab b is
  // gamma_dot <y>_b + <u>_b. A linear profile with the imposed rate means <u>_b is the same in
  // every slab.
  constexpr int kBins = 8;
  std::vector<double> u_sum(kBins, 0), y_sum(kBins, 0), m_sum(kBins, 0);
  const double sample_strain = 2.5;
  const long sample_every = 50, samples = std::lround(sample_strain * u.steps_per_strain) / sample_every;
  double Ly_mean = 0, tau_mean = 0, syy_mean = 0;
  for (long s = 0; s < samples; ++s) {
    sim->run(sample_every);
    const Measurement m = sim->measure_stress();  // the control needs the stress every step
    tau_mean += m.tau / samples;
    syy_mean += m.stress.m[1][1] / samples;
    const Particles& p = sim->particles();
    const double Ly = sim->cell().length().y;
    Ly_mean += Ly / samples;
    for (std::size_t i = 0; i < p.n_owned; ++i) {
      const double yw = p.x[i].y - Ly * std::floor(p.x[i].y / Ly);
      const int b = std::min(kBins - 1, static_cast<int>(kBins * yw / Ly));
      u_sum[b] += p.mass[i] * (p.v[i].x - u.rate * p.x[i].y);
      y_sum[b] += p.mass[i] * yw;
      m_sum[b] += p.mass[i];
    }
  }
  std::vector<double> ub(kBins), yb(kBins), vb(kBins);
  double u_avg = 0;
  for (int b = 0; b < kBins; ++b) {
    ub[b] = u_sum[b] / m_sum[b];
    yb[b] = y_sum[b] / m_sum[b];
    vb[b] = u.rate * yb[b] + ub[b];
    u_avg += ub[b] / kBins;
  }
  // Fixed slope gamma_dot, y_c fitted: v = gamma_dot (y - y_c) with y_c = -<u>/gamma_dot.
  const double scale = u.rate * Ly_mean;
  double dev = 0;
  for (int b = 0; b < kBins; ++b) dev = std::max(dev, std::abs(ub[b] - u_avg) / scale);
  // Free least-squares slope of v_b against y_b: the local shear rate in the bulk.
  double ym = 0, vm = 0;
  for (int b = 0; b < kBins; ++b) { ym += yb[b] / kBins; vm += vb[b] / kBins; }
  double sxy = 0, sxx = 0;
  for (int b = 0; b < kBins; ++b) { sxy += (yb[b] - ym) * (vb[b] - vm); sxx += (yb[b] - ym) * (yb[b] - ym); }
  const double fitted_rate = sxy / sxx;

  std::printf("velocity profile over strain %.1f (%ld samples, %d slabs, L_y = %.3f d):\n", sample_strain, samples, kBins,
              Ly_mean);
  for (int b = 0; b < kBins; ++b)
    std::printf("  y/L_y = %.3f  v_x/(gamma_dot L_y) = %+.4f  linear %+.4f  dev %+.4f\n", yb[b] / Ly_mean,
                vb[b] / scale, (u.rate * yb[b] + u_avg) / scale, (ub[b] - u_avg) / scale);
  std::printf("  max |v_b - gamma_dot (y_b - y_c)| / (gamma_dot L_y) = %.4f; fitted slope / gamma_dot = %.4f; "
              "y_c/L_y = %.3f; <tau>/<sigma_yy> = %.4f, <sigma_yy>/P = %.4f; %.1f s\n",
              dev, fitted_rate / u.rate, -u_avg / u.rate / Ly_mean, tau_mean / syy_mean, syy_mean / kP,
              wall_seconds() - t_start);

  // The slab means fluctuate slowly (long-wavelength, sign-changing deviations with a
  // correlation strain ~0.5, physical for 400 spheres at I = 0.01, the same at I = 0.03):
  // over windows of strain 1 the deviation measured 0.02-0.08, over strain 2 0.02-0.05
  // (two packings, 12 windows). 7% over strain 2.5 leaves margin; a shear band, which puts the
  // jump gamma_dot L_y into a few slabs, deviates by 20-40%.
  EXPECT_LT(dev, 0.07);
  // A sinusoidal deviation of amplitude A tilts the least-squares slope by up to ~2A.
  EXPECT_NEAR(fitted_rate / u.rate, 1.0, 0.15);
}

// ------------------------------------------------------------------------------------------
// 3. Steady-state detection and block averaging on synthetic series with known statistics.
// ------------------------------------------------------------------------------------------
namespace {

// Stationary AR(1) x_{n+1} = a x_n + sqrt(1 - a^2) eta: unit variance, correlation a^lag.
struct Ar1 {
  double a, x = 0;
  std::normal_distribution<double> g{0.0, 1.0};
  double next(std::mt19937_64& rng) {
    x = a * x + std::sqrt(1 - a * a) * g(rng);
    return x;
  }
};

// Synthetic time series in strain 0..10 (1000 samples), p, mu, phi around constant means
// with AR(1) noise; p and mu may carry a linear drift (relative change over the window).
std::vector<SystemSample> synthetic_series(std::uint64_t seed, double p_drift_over_window, double mu_drift_over_window,
                                           double window) {
  std::mt19937_64 rng(seed);
  Ar1 np{0.9}, nm{0.9}, nf{0.9}, nc{0.9};
  for (int i = 0; i < 200; ++i) { np.next(rng); nm.next(rng); nf.next(rng); nc.next(rng); }  // stationary start
  std::vector<SystemSample> out;
  const double p0 = 1000, mu0 = 0.1, phi0 = 0.64, end = 10;
  for (int n = 0; n < 1000; ++n) {
    SystemSample s;
    s.strain = 0.01 * (n + 1);
    s.time = s.strain;  // shear rate 1
    const double ramp = std::max(0.0, s.strain - (end - window)) / window;  // 0 -> 1 over the window
    const double p = p0 * (1 + p_drift_over_window * ramp + 0.02 * np.next(rng));
    const double mu = mu0 * (1 + mu_drift_over_window * ramp + 0.03 * nm.next(rng));
    s.m.pressure = p;
    s.m.stress.m[0][0] = s.m.stress.m[1][1] = s.m.stress.m[2][2] = p;
    s.m.tau = mu * p;
    s.m.stress.m[0][1] = s.m.stress.m[1][0] = -s.m.tau;
    s.m.volume_fraction = phi0 * (1 + 0.002 * nf.next(rng));
    s.m.coordination = 6 * (1 + 0.01 * nc.next(rng));
    out.push_back(s);
  }
  return out;
}

}  // namespace

TEST(SteadyState, StationaryNoiseIsSteady) {
  // Noise 2% on p with correlation time ~10 samples: halves of an 800-sample window agree to
  // ~0.6% (1 sigma), well inside the 2% tolerance.
  int reached = 0;
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    const auto series = synthetic_series(seed, 0.0, 0.0, 8.0);
    const SteadyState st = detect_steady_state(series, 2.0, 8.0, 0.02, 1.0, 1.0, 1e5, 1.0);
    std::printf("seed %llu: reached %d (%s), <p> %.2f +- %.2f, <mu> %.4f +- %.4f, <phi> %.5f, window %.2f-%.2f\n",
                static_cast<unsigned long long>(seed), st.reached, st.reason.c_str(), st.pressure.mean,
                st.pressure.error, st.mu.mean, st.mu.error, st.phi.mean, st.window_start_strain,
                st.window_end_strain);
    reached += st.reached;
    EXPECT_NEAR(st.window_start_strain, 2.0, 0.011);
    EXPECT_NEAR(st.window_end_strain, 10.0, 1e-9);
    EXPECT_NEAR(st.pressure.mean, 1000, 4 * st.pressure.error);  // mean within 4 standard errors
    EXPECT_NEAR(st.mu.mean, 0.1, 4 * st.mu.error);
    EXPECT_NEAR(st.sigma_yy.mean, st.pressure.mean, 1e-9);  // isotropic by construction
    // I = gamma_dot d / sqrt(p / rho) and p* = p d / k with the arguments given.
    EXPECT_NEAR(st.I.mean * std::sqrt(st.pressure.mean), 1.0, 0.01);  // Jensen: 2% noise -> 1e-4
    EXPECT_NEAR(st.p_star.mean, st.pressure.mean / 1e5, 1e-12);
  }
  EXPECT_EQ(reached, 5);
}

TEST(SteadyState, DriftingPressureIsNotSteady) {
  // p rises 10% over the window: the halves differ by 5% > max(2%, 3 standard errors ~2%).
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    const auto series = synthetic_series(seed, 0.10, 0.0, 8.0);
    const SteadyState st = detect_steady_state(series, 2.0, 8.0, 0.02, 1.0, 1.0, 1e5, 1.0);
    std::printf("seed %llu: reached %d, reason '%s'\n", static_cast<unsigned long long>(seed), st.reached,
                st.reason.c_str());
    EXPECT_FALSE(st.reached);
    EXPECT_NE(st.reason.find("p drifts"), std::string::npos) << st.reason;
    EXPECT_EQ(st.reason.find("mu drifts"), std::string::npos) << st.reason;  // mu = tau/p is stationary
    EXPECT_EQ(st.reason.find("phi drifts"), std::string::npos) << st.reason;
  }
}

TEST(SteadyState, DriftingFrictionIsNotSteady) {
  // mu rises 15% over the window (halves differ by 7.5%, noise 3%) while p stays put.
  const auto series = synthetic_series(2, 0.0, 0.15, 8.0);
  const SteadyState st = detect_steady_state(series, 2.0, 8.0, 0.02, 1.0, 1.0, 1e5, 1.0);
  std::printf("mu drift: reached %d, reason '%s'\n", st.reached, st.reason.c_str());
  EXPECT_FALSE(st.reached);
  EXPECT_NE(st.reason.find("mu drifts"), std::string::npos) << st.reason;
  EXPECT_EQ(st.reason.find("p drifts"), std::string::npos) << st.reason;
}

TEST(SteadyState, TooShortRunIsNotSteady) {
  const auto series = synthetic_series(1, 0.0, 0.0, 8.0);
  const SteadyState st = detect_steady_state(series, 6.0, 8.0, 0.02, 1.0, 1.0, 1e5, 1.0);
  EXPECT_FALSE(st.reached);
  EXPECT_NE(st.reason.find("too short"), std::string::npos) << st.reason;
}

TEST(Statistics, BlockAverageMatchesAr1StandardError) {
  // For AR(1) with coefficient a and variance s^2, the standard error of the mean of N samples
  // is sqrt(s^2 / N (1 + a) / (1 - a)) for N >> 1/(1 - a).
  const std::size_t N = 1 << 15;
  for (double a : {0.0, 0.5, 0.9}) {
    const double analytic = std::sqrt(1.0 / N * (1 + a) / (1 - a));
    double ratio_sum = 0, worst = 0, z2 = 0;
    const int series = 20;
    for (int k = 0; k < series; ++k) {
      std::mt19937_64 rng(100 + k);
      Ar1 ar{a};
      ar.x = std::normal_distribution<double>(0, 1)(rng);  // stationary start
      std::vector<double> x(N);
      for (auto& v : x) v = ar.next(rng);
      const MeanError me = block_average(x);
      EXPECT_EQ(me.samples, N);
      const double r = me.error / analytic;
      ratio_sum += r;
      worst = std::max(worst, std::abs(r - 1));
      z2 += me.mean * me.mean / (analytic * analytic);
    }
    const double mean_ratio = ratio_sum / series;
    std::printf("AR(1) a = %.1f: analytic SE %.3e, block_average/analytic: mean %.3f, worst |r - 1| %.3f, "
                "rms(mean)/SE %.3f\n",
                a, analytic, mean_ratio, worst, std::sqrt(z2 / series));
    // Measured mean ratio 1.13-1.15: taking the largest estimate over block sizes biases it up
    // (the last levels have only 8-15 blocks, ~25% scatter each); single series within 0.5.
    EXPECT_NEAR(mean_ratio, 1.0, 0.3);
    EXPECT_LT(worst, 0.75);
  }
}

// ------------------------------------------------------------------------------------------
// 4. End to end: the scene reader and run_simple_shear on a small scene-unit system.
// ------------------------------------------------------------------------------------------
TEST(SimpleShear, SmallSceneEndToEnd) {
  const double t_start = wall_seconds();
  const char* toml = R"(
[scene]
type = "simple_shear"
seed = 3
[particles]
count = 256
mean_diameter = 2.2
polydispersity = 2.0
density = 2000
[contact]
stiffness = 1e8
restitution = 0.804
friction = 0.01
rolling_friction = 0
[time]
dt_over_tc = 0.02
[shear]
mode = "stress_controlled"
inertial_number = 0.01
p_star = 0.01
[stress_control]
gain = 0.2                # default 0.02: sigma_yy of 256 spheres wanders +-15% over strain 0.2
[run]
strain = 1.5
[steady]
min_strain = 0.4
window_strain = 1.0
[output]
quiet = true
snapshot_strain = 0       # a snapshot observer would write to the (absent) run file
time_series_strain = 0.002
)";
  Config cfg = Config::from_string(toml, {}, "test_simple_shear.toml");
  const SceneConfig scene = read_scene_config(cfg);
  const SimpleShearResult r = run_simple_shear(scene, nullptr);
  const SteadyState& st = r.steady;
  std::printf("scene N = 256: preparation %ld steps (%.1f s), shear %ld steps (%.1f s)\n", r.preparation_steps,
              r.preparation_seconds, r.shear_steps, r.shear_seconds);
  std::printf("  steady: reached %d (%s), window strain %.3f-%.3f, %zu samples\n", st.reached, st.reason.c_str(),
              st.window_start_strain, st.window_end_strain, st.mu.samples);
  std::printf("  sigma_yy/target %.4f +- %.4f, I %.5f +- %.5f, p* %.5f +- %.5f, p/sigma_yy %.4f\n",
              st.sigma_yy.mean / scene.pressure, st.sigma_yy.error / scene.pressure, st.I.mean, st.I.error,
              st.p_star.mean, st.p_star.error, st.pressure.mean / st.sigma_yy.mean);
  std::printf("  mu %.4f +- %.4f, mu_yy %.4f +- %.4f, phi %.4f +- %.4f, C %.3f +- %.3f (without rattlers %.3f, "
              "rattlers %.3f), onset strain %.3f; %.1f s\n",
              st.mu.mean, st.mu.error, st.mu_yy.mean, st.mu_yy.error, st.phi.mean, st.phi.error, st.C.mean,
              st.C.error, st.C_no_rattlers.mean, st.rattler_fraction.mean, st.onset_strain, wall_seconds() - t_start);

  EXPECT_NEAR(st.window_end_strain - st.window_start_strain, 1.0, 0.02);
  // Halves of the window agreed in all 9 runs tried (seeds 1-5, gains 0.02 and 0.2).
  EXPECT_TRUE(st.reached) << st.reason;
  // Stress control holds sigma_yy itself. With gain 0.2 its mean over strain 1 measured
  // within 0.5% of the target over four seeds (block error 0.7-1.4%); with the default gain
  // 0.02 within 1.4% (error 1.5-2.6%), too close to a 2% bound.
  EXPECT_NEAR(st.sigma_yy.mean / scene.pressure, 1.0, 0.02);
  // I and p* use p = tr(sigma)/3, which differs from sigma_yy by the normal-stress differences
  // (p/sigma_yy measured 0.97-1.02 here, so I within 1.5% and p* within 3%): 6%.
  EXPECT_NEAR(st.I.mean / scene.inertial_number, 1.0, 0.06);
  EXPECT_NEAR(st.p_star.mean / scene.p_star, 1.0, 0.06);
  // Nearly frictionless (mu_p = 0.01) spheres at I = 0.01: mu ~ 0.1-0.15, phi ~ 0.64-0.67 at
  // p* = 0.01, C ~ 6 (isostatic) plus a softness excess (Peyneau & Roux 2008 for frictionless
  // spheres: mu ~ 0.1, phi ~ 0.64 in the quasi-static rigid limit). Measured here over five
  // seeds: mu 0.143-0.167, phi 0.662-0.665, C 6.40-6.48 (6.57-6.63 without rattlers).
  EXPECT_GT(st.mu.mean, 0.08);
  EXPECT_LT(st.mu.mean, 0.2);
  EXPECT_GT(st.phi.mean, 0.60);
  EXPECT_LT(st.phi.mean, 0.70);
  EXPECT_GT(st.C.mean, 5.0);
  EXPECT_LT(st.C.mean, 7.0);
  EXPECT_GE(st.C_no_rattlers.mean, st.C.mean);  // rattlers carry few contacts
  EXPECT_GT(st.rattler_fraction.mean, 0.0);
  EXPECT_LT(st.rattler_fraction.mean, 0.2);
}
