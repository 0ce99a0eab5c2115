// Probe (draft): timings and measured values for the simple-shear tests.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <numbers>
#include <random>
#include <vector>

#include "analysis/statistics.hpp"
#include "analysis/time_series.hpp"
#include "boundaries/stress_control.hpp"
#include "cases/packing.hpp"
#include "cases/simple_shear/simple_shear.hpp"
#include "contact/parameter_helpers.hpp"
#include "core/config.hpp"
#include "core/scene_config.hpp"
#include "core/simulation.hpp"

using namespace rheodem;

namespace {

double now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// Dimensionless units: mean diameter d = 1 (w = 2: d in [2/3, 4/3]), rho = 1, k = 1e5.
constexpr double kD = 1.0, kRho = 1.0, kK = 1e5, kPStar = 0.01, kI = 0.01;
constexpr double kP = kPStar * kK / kD;

struct Units {
  double meff, gamma, tc, dt, rate;
};

Units units(double dt_over_tc) {
  Units u;
  u.meff = 0.5 * sphere_mass(0.5 * kD, kRho);
  u.gamma = dashpot_for_restitution(kK, 0.804, u.meff);
  u.tc = contact_duration(kK, u.gamma, u.meff);
  u.dt = dt_over_tc * u.tc;
  u.rate = kI * std::sqrt(kP / kRho) / kD;
  return u;
}

ContactParams contact_params(const Units& u) {
  ContactParams cp;
  cp.normal.k1 = cp.normal.k2max = kK;
  cp.normal.gamma = u.gamma;
  cp.tangential = {0.286 * kK, 0.286 * u.gamma, 0.01, 0.01};
  return cp;
}

StressControlParams control_params(const Units& u, double target, double gain) {
  StressControlParams c;
  c.target = target;
  c.gain_p = gain;
  c.stiffness = kK;
  c.diameter = kD;
  c.contact_time = u.tc;
  return c;
}

}  // namespace

struct Prepared { Particles p; Vec3 box; };

const Prepared& prepared() {
  static const Prepared prep = [] {
    const Units u = units(0.02);
    Packing gas = random_packing(400, 2.0 / 3.0, 4.0 / 3.0, kRho, 0.35, 7);
    PeriodicCell cell(gas.box, {true, true, true});
    Simulation sim(std::move(gas.particles), cell, contact_params(u), u.dt, 0.1 * kD);
    StressControlParams cp = control_params(u, kP, 0.2);
    cp.max_rate = 0.05 / u.tc;
    sim.add_control(std::make_unique<StressControl>(cp, StressControl::Mode::isotropic));
    long steps = 0;
    int quiet = 0;
    while (steps < 200000 && quiet < 4) {
      sim.run(500);
      steps += 500;
      const Measurement m = sim.measure_stress();
      const bool at = std::abs(m.pressure / kP - 1) < 0.02, calm = m.kinetic_stress.trace() / 3 < 0.01 * kP;
      quiet = at && calm ? quiet + 1 : 0;
    }
    Prepared out;
    const Particles& q = sim.particles();
    for (std::size_t i = 0; i < q.n_owned; ++i) out.p.add(q.id[i], q.radius[i], kRho, q.x[i], q.v[i], q.w[i]);
    out.box = sim.cell().length();
    return out;
  }();
  return prep;
}

void probe(double gain, double pre, double post, double mr = 0.1) {
  const Units u = units(0.02);
  PeriodicCell cell(prepared().box, {true, true, true});
  cell.enable_lees_edwards(0.0);
  Simulation sim(prepared().p, cell, contact_params(u), u.dt, 0.1 * kD);
  double t0 = now();
  Particles& p = sim.particles();
  const double y0 = 0.5 * sim.cell().length().y;
  for (std::size_t i = 0; i < p.n_owned; ++i) p.v[i].x += u.rate * (p.x[i].y - y0);
  sim.cell().set_shear_rate(u.rate);
  sim.set_streaming_profile(u.rate);
  StressControlParams sc = control_params(u, kP, gain);
  sc.max_rate = mr * u.rate;
  auto ctl = std::make_unique<StressControl>(sc, StressControl::Mode::yy);
  StressControl* h = ctl.get();
  sim.add_control(std::move(ctl));
  const long per_strain = std::lround(1.0 / (u.rate * u.dt));
  std::vector<double> syy;
  auto phase = [&](long n) {
    for (long s = 0; s < n; ++s) { sim.step(); syy.push_back(sim.measure_stress().stress.m[1][1]); }
  };
  phase(pre * per_strain);
  h->set_target(2 * kP);
  const std::size_t step_at = syy.size();
  phase(post * per_strain);
  std::printf("gain %.3f maxrate %.2f: %.2f s, Ly %.4f\n", gain, mr, now() - t0, sim.cell().length().y);
  for (long w : {100L, 300L, 1000L, 3000L}) {
    std::vector<double> rm(syy.size(), NAN);
    double acc = 0;
    for (std::size_t i = 0; i < syy.size(); ++i) {
      acc += syy[i];
      if (i >= (std::size_t)w) acc -= syy[i - w];
      if (i + 1 >= (std::size_t)w) rm[i] = acc / w;
    }
    double mx_before = -1e30, mn_before = 1e30, mx_after = -1e30;
    std::size_t settle = 0;
    for (std::size_t i = step_at / 2; i < step_at; ++i) { mx_before = std::max(mx_before, rm[i]); mn_before = std::min(mn_before, rm[i]); }
    for (std::size_t i = step_at + w; i < syy.size(); ++i) { mx_after = std::max(mx_after, rm[i]); }
    for (std::size_t i = step_at + w; i < syy.size(); ++i) if (rm[i] > 1.95 * kP) { settle = i - step_at; break; }
    std::printf("w %ld: before [%.3f %.3f] P, after max %.3f P, settle(95%%) %zu steps = %.3f strain = %.0f tc\n", w,
                mn_before / kP, mx_before / kP, mx_after / kP, settle, settle * u.rate * u.dt, settle * u.dt / u.tc);
  }
  const int nb = (pre + post) / 0.02;
  for (int k = 0; k < nb; ++k) {
    const std::size_t a = k * syy.size() / nb, b = (k + 1) * syy.size() / nb;
    double m = 0; for (std::size_t i = a; i < b; ++i) m += syy[i]; m /= (b - a);
    std::printf(" %.3f", m / kP);
  }
  std::printf("\n");
}

TEST(Probe, Gains) {
  for (double g : {0.1, 0.2, 0.4}) probe(g, 0.4, 0.4, 0.0);
  probe(0.2, 0.4, 0.4, 1.0);
}
