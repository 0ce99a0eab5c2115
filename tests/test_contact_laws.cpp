// Physics tests of the contact laws: each test compares a measured quantity with an analytic
// result that a wrong force, torque, history update or integrator would change.
//
//  1. Normal collision (linear spring-dashpot): restitution and contact duration vs analytic,
//     convergence in dt.
//  2. Oblique frictional impact in gross sliding: J_t = mu * int |f_n| dt, spin-up of both spheres.
//  3. Rolling resistance stops a rolling sphere at the analytic distance; without it, it rolls on.
//  4. Hysteretic (Luding 2008) normal law: loading, unloading, plastic overlap, reloading, k2max,
//     cohesive minimum.
//  5. Torsion and rolling resistance: oppose the relative motion, Coulomb saturation, history.
//  6. select_contact_law compiles only what is asked for.
//  7. Conservation of linear and angular momentum in a frictional, resisted binary collision.
//
// Dimensionless units: sphere diameter 1, density 1, binary contact duration 1.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <ostream>
#include <type_traits>
#include <vector>

#include "core/periodic_cell.hpp"
#include "contact/contact_law.hpp"
#include "contact/parameter_helpers.hpp"
#include "core/particles.hpp"
#include "engine/simulation.hpp"
#include "core/config.hpp"
#include "cases/scene_config.hpp"

using namespace rheodem;

namespace {

constexpr double kRadius = 0.5;
constexpr double kDensity = 1.0;
constexpr double kContactTime = 1.0;
constexpr double kSkin = 0.1;

double mass_of(double r, double rho = kDensity) { return sphere_mass(r, rho); }
double inertia_of(double r, double rho = kDensity) { return 0.4 * mass_of(r, rho) * r * r; }
const double kMass = mass_of(kRadius);
const double kPairMass = 0.5 * kMass;  // reduced mass of two equal spheres

// An open (non-periodic) box: the neighbour domain is the particles' bounding box.
PeriodicCell open_space() { return PeriodicCell(Vec3{1, 1, 1}, {false, false, false}); }

double overlap_of(const Particles& p, std::size_t i, std::size_t j) {
  return p.radius[i] + p.radius[j] - norm(p.x[i] - p.x[j]);
}

// Linear spring-dashpot normal law with duration t_c and restitution e for reduced mass m_eff.
ContactParams linear_params(double e, double t_c = kContactTime, double m_eff = kPairMass) {
  const SpringDashpot sd = from_duration_restitution(t_c, e, m_eff);
  ContactParams cp;
  cp.normal.k1 = sd.k;
  cp.normal.k2max = sd.k;
  cp.normal.gamma = sd.gamma;
  cp.damping = DampingMode::constant;
  return cp;
}

// One binary collision run in a Simulation (particles 0 and 1).
struct Collision {
  Particles before, after;        // states before the first step and after the contact ended
  double t_start = 0, t_end = 0;  // interpolated times at which the overlap crosses zero
  bool ended = false;
  std::vector<double> energy;     // kinetic + rotational + elastic after each step in contact
  double duration() const { return t_end - t_start; }
};

// Steps the two particles of p until their contact has begun and ended again (or max_steps).
// The zero crossings of the overlap are interpolated linearly between steps: the drift moves
// positions at constant velocity within a step, so this is the scheme's own crossing time.
Collision collide(Particles p, const ContactParams& cp, double dt, long max_steps = 100000) {
  Collision out;
  out.before = p;
  Simulation sim(std::move(p), open_space(), cp, dt, kSkin);
  sim.initialise();
  double prev = overlap_of(sim.particles(), 0, 1);
  EXPECT_LE(prev, 0.0) << "the spheres must start apart";
  bool in_contact = false;
  for (long s = 0; s < max_steps; ++s) {
    const double t0 = sim.time();
    sim.step();
    const double now = overlap_of(sim.particles(), 0, 1);
    const double crossing = t0 + dt * prev / (prev - now);
    if (!in_contact && now > 0) {
      in_contact = true;
      out.t_start = crossing;
    }
    if (in_contact && now <= 0) {
      out.t_end = crossing;
      out.ended = true;
      break;
    }
    if (in_contact) {
      const Measurement m = sim.measure();
      out.energy.push_back(m.kinetic_energy + m.rotational_energy + m.elastic_energy);
    }
    prev = now;
  }
  out.after = sim.particles();
  out.after.drop_ghosts();
  return out;
}

// Two equal spheres approaching along x with speed v_n each and sliding past each other along
// y with speed v_t each (0 at -x moves +y, 1 at +x moves -y). The surface gap is closed after
// t_gap; the y offsets centre the contact on the x axis, so that the line of centres turns
// symmetrically about x during the contact (its first-order tilt cancels in the impulses).
Particles head_on_pair(double v_n, double t_gap, double v_t = 0, double t_c = kContactTime) {
  Particles p;
  const double x = kRadius + v_n * t_gap;
  const double y = v_t * (t_gap + 0.5 * t_c);
  p.add(0, kRadius, kDensity, {-x, -y, 0}, {v_n, v_t, 0});
  p.add(1, kRadius, kDensity, {x, y, 0}, {-v_n, -v_t, 0});
  return p;
}

double relative_normal_speed(const Particles& p) { return p.v[0].x - p.v[1].x; }

// For the analytic linear spring-dashpot collision: int |f_n| dt / int f_n dt over the contact.
// The dashpot makes f_n attractive near the end of the contact, where the Coulomb limit
// mu |f_n| still acts, so the tangential impulse exceeds mu J_n by this factor.
double abs_to_signed_normal_impulse(double k, double gamma, double m_eff) {
  const double eta = gamma / (2 * m_eff);
  const double w = std::sqrt(k / m_eff - eta * eta);
  const double tc = std::numbers::pi / w;
  auto f = [&](double t) {  // per unit approach speed and reduced mass
    const double decay = std::exp(-eta * t);
    const double delta = decay * std::sin(w * t) / w;
    const double rate = decay * (std::cos(w * t) - eta / w * std::sin(w * t));
    return (k / m_eff) * delta + 2 * eta * rate;
  };
  const int n = 100000;  // midpoint rule
  double signed_sum = 0, abs_sum = 0;
  for (int i = 0; i < n; ++i) {
    const double v = f((i + 0.5) * tc / n);
    signed_sum += v;
    abs_sum += std::abs(v);
  }
  return abs_sum / signed_sum;
}

ContactInput pair_input(double overlap, double r_i = kRadius, double r_j = kRadius,
                        double dt = 1e-3) {
  ContactInput c;
  c.n = {1, 0, 0};
  c.overlap = overlap;
  c.r_i = r_i;
  c.r_j = r_j;
  c.m_eff = kPairMass;
  c.dt = dt;
  return c;
}

}  // namespace

// =============================================================================================
// 1. Normal collision: restitution and contact duration converge to the analytic values of
//    the linear spring-dashpot, e = exp(-gamma t_c / 2 m_eff), t_c = pi / sqrt(k/m - eta^2).
// =============================================================================================

TEST(NormalCollision, ParameterHelpersRoundTrip) {
  const double m_eff = 0.37;
  for (double e : {0.804, 0.469}) {
    const SpringDashpot sd = from_duration_restitution(2.5e-4, e, m_eff);
    EXPECT_NEAR(contact_duration(sd.k, sd.gamma, m_eff), 2.5e-4, 1e-15);
    EXPECT_NEAR(restitution(sd.k, sd.gamma, m_eff), e, 1e-13);
    EXPECT_NEAR(dashpot_for_restitution(sd.k, e, m_eff), sd.gamma, 1e-10 * sd.gamma);
  }
  EXPECT_EQ(restitution(1.0, 10.0, 1.0), 0.0);  // overdamped: no rebound
}

struct NormalErrors { double e_rel = 0, tc_rel = 0; };

// Largest relative errors of e and t_c over contacts that begin at different phases of a
// time step (the dashpot force jumps at the start and end of a contact, so a single phase
// can hit a lucky cancellation).
NormalErrors worst_normal_errors(double e, double steps_per_contact) {
  const ContactParams cp = linear_params(e);
  const double e_exact = restitution(cp.normal.k1, cp.normal.gamma, kPairMass);
  const double tc_exact = contact_duration(cp.normal.k1, cp.normal.gamma, kPairMass);
  const double v_n = 5e-3;  // max overlap ~ 2 v_n t_c / pi ~ 0.3 % of d
  const double dt = tc_exact / steps_per_contact;
  constexpr int kPhases = 8;
  NormalErrors worst;
  for (int ph = 0; ph < kPhases; ++ph) {
    const double t_gap = dt * (3 + (ph + 0.5) / kPhases);
    const Collision c = collide(head_on_pair(v_n, t_gap), cp, dt);
    EXPECT_TRUE(c.ended);
    EXPECT_NEAR(c.t_start, t_gap, 1e-12);  // free flight is exact
    const double e_meas = -relative_normal_speed(c.after) / relative_normal_speed(c.before);
    worst.e_rel = std::max(worst.e_rel, std::abs(e_meas - e_exact) / e_exact);
    worst.tc_rel = std::max(worst.tc_rel, std::abs(c.duration() - tc_exact) / tc_exact);
  }
  return worst;
}

struct NormalCase {
  double e;
  double e_bound, tc_bound;  // at t_c/dt = 50: about twice the measured worst error
};

void PrintTo(const NormalCase& c, std::ostream* os) { *os << "e = " << c.e; }

class NormalCollisionConvergence : public ::testing::TestWithParam<NormalCase> {};

TEST_P(NormalCollisionConvergence, RestitutionAndDurationConverge) {
  const NormalCase nc = GetParam();
  const double resolutions[] = {10, 20, 50, 100};  // t_c / dt
  std::vector<NormalErrors> err;
  for (double n : resolutions) {
    err.push_back(worst_normal_errors(nc.e, n));
    std::printf("[normal collision e=%.3f] t_c/dt = %3.0f  max rel. error: e %.3e  t_c %.3e\n", nc.e,
                n, err.back().e_rel, err.back().tc_rel);
  }
  for (std::size_t i = 1; i < err.size(); ++i) {
    EXPECT_LT(err[i].e_rel, err[i - 1].e_rel) << "t_c/dt = " << resolutions[i];
    EXPECT_LT(err[i].tc_rel, err[i - 1].tc_rel) << "t_c/dt = " << resolutions[i];
  }
  // Second-order convergence from t_c/50 to t_c/100: the dashpots see the predicted
  // velocity v(t+dt/2) + dt/2 f(t)/m (Simulation's velocity predictor); with the plain
  // half-step velocity the scheme would be first order (ratio 0.5).
  EXPECT_LT(err[3].e_rel, 0.3 * err[2].e_rel);
  EXPECT_LT(err[3].tc_rel, 0.3 * err[2].tc_rel);
  EXPECT_LT(err[2].e_rel, nc.e_bound);
  EXPECT_LT(err[2].tc_rel, nc.tc_bound);
}

INSTANTIATE_TEST_SUITE_P(Restitution, NormalCollisionConvergence,
                         ::testing::Values(NormalCase{0.804, 1.0e-3, 3e-4},
                                           NormalCase{0.469, 3.5e-3, 2.5e-4}));

// =============================================================================================
// 2. Oblique impact in gross sliding: the Coulomb force mu |f_n| acts throughout, so per sphere
//    |dv_t| = mu R |dv_n| and |dw| = (5/2) mu R |dv_n| / r, R = int|f_n| / int f_n (analytic).
// =============================================================================================

class SlidingImpact : public ::testing::TestWithParam<double> {};

TEST_P(SlidingImpact, TangentialImpulseIsMuTimesNormalImpulse) {
  const double e = GetParam();
  constexpr double kMu = 0.3, kMuStatic = 0.4;  // sliding follows the dynamic coefficient
  // v_t / v_n: the spring slips from the first step, and each step's spring increment
  // k_t dt v_slip exceeds (mu_s - mu_d) |f_n|, so the contact never re-sticks.
  constexpr double kSlipRatio = 50;
  ContactParams cp = linear_params(e);
  cp.tangential.k = 0.286 * cp.normal.k1;
  cp.tangential.mu_s = kMuStatic;
  cp.tangential.mu_d = kMu;
  const double dt = kContactTime / 100;
  // Slow approach: the line of centres turns by only ~ 2 v_t t_c / d = 5e-4 rad.
  const double v_n = 5e-6, v_t = kSlipRatio * v_n;
  // The tensile dashpot force jumps to zero at separation, so a single collision carries a
  // sawtooth error of up to ~gamma v_sep dt in int|f_n| (+-0.45 % here) depending on where
  // in a step the contact starts; the mean over start phases removes it.
  constexpr int kPhases = 8;
  Vec3 dv_mean[2], dw_mean[2];
  for (int k = 0; k < kPhases; ++k) {
    const Collision c = collide(head_on_pair(v_n, (3.0 + k / double(kPhases)) * dt, v_t), cp, dt);
    ASSERT_TRUE(c.ended);
    for (std::size_t i : {0u, 1u}) {
      dv_mean[i] += (1.0 / kPhases) * (c.after.v[i] - c.before.v[i]);
      dw_mean[i] += (1.0 / kPhases) * (c.after.w[i] - c.before.w[i]);
    }
  }

  const double ratio = abs_to_signed_normal_impulse(cp.normal.k1, cp.normal.gamma, kPairMass);
  for (std::size_t i : {0u, 1u}) {
    const Vec3 dv = dv_mean[i];
    const Vec3 dw = dw_mean[i];
    const double sign = i == 0 ? 1.0 : -1.0;  // sphere 0 moves +x, +y
    const double dvn = -sign * dv.x;          // magnitude of the normal velocity change
    EXPECT_NEAR(dvn, (1 + e) * v_n, 1e-2 * (1 + e) * v_n);
    const double dvt_expected = kMu * ratio * dvn;
    const double dvt = -sign * dv.y;          // friction opposes the sliding
    std::printf("[sliding impact e=%.3f] sphere %zu: int|f_n|/int f_n = %.4f  "
                "dv_t/(mu dv_n) = %.4f  dw_z r/(2.5 mu dv_n) = %.4f\n",
                e, i, ratio, dvt / (kMu * dvn), -dw.z * kRadius / (2.5 * kMu * dvn));
    // Phase mean measured within 0.15 % at t_c/dt = 100; the |f_n| excess over f_n is 0.9 %
    // (e = 0.804) and 7.7 % (e = 0.469).
    EXPECT_NEAR(dvt, dvt_expected, 4e-3 * dvt_expected);
    // Both spheres spin up about -z: the friction on 0 (along -y) acts at +r x from its centre,
    // that on 1 (along +y) at -r x.
    const double dw_expected = kRadius * kMass * dvt_expected / inertia_of(kRadius);  // r J_t / I
    EXPECT_NEAR(dw.z, -dw_expected, 4e-3 * dw_expected);
    EXPECT_NEAR(dw.x, 0, 1e-9 * std::abs(dw.z));
    EXPECT_NEAR(dw.y, 0, 1e-9 * std::abs(dw.z));
    EXPECT_NEAR(dv.z, 0, 1e-12 * v_n);
  }
}

INSTANTIATE_TEST_SUITE_P(Restitution, SlidingImpact, ::testing::Values(0.804, 0.469));

// =============================================================================================
// 3. Rolling resistance: a sphere rolling without slip on a (pinned, 1000x larger) sphere under
//    gravity decelerates at a = (5/7) mu_r g a_eff / r: the resisting torque mu_r a_eff m g
//    acts on the moment of inertia (7/5) m r^2 about the contact point.
// =============================================================================================

struct RollingRun {
  double t_stop = -1;    // first time v_x <= 0
  double x_final = 0;    // displacement along x at the end
  double v_final = 0, w_final = 0;  // |v|, |w| r at the end
  double v_at_t_ref = 0;  // v_x at t_ref
};

RollingRun roll(double mu_r, double v0, double t_ref, double t_total) {
  constexpr double kFloorRatio = 1000;  // floor radius / sphere radius
  constexpr double kGravity = 1.0;
  constexpr double kSphereFloorTime = 0.05;  // normal contact duration with the floor
  const double R = kFloorRatio * kRadius;
  // Sphere-floor contact: reduced mass ~ m; moderate damping kills the normal vibration.
  ContactParams cp = linear_params(0.5, kSphereFloorTime, kMass);
  cp.tangential.k = 2.0 / 7.0 * cp.normal.k1;
  cp.tangential.gamma = cp.normal.gamma;
  cp.tangential.mu_s = cp.tangential.mu_d = 0.5;  // ample for rolling without slip
  cp.rolling.k = 2.0 / 7.0 * cp.normal.k1;
  cp.rolling.gamma = std::sqrt(1.4 * kMass * cp.rolling.k);  // rolling mode half-critical
  cp.rolling.mu = mu_r;
  const double sag = kMass * kGravity / cp.normal.k1;  // static overlap

  Particles p;
  // Rolling without slip about the contact point, which lies at mid-overlap (arm r - sag/2).
  p.add(0, kRadius, kDensity, {0, 0, 0}, {v0, 0, 0}, {0, v0 / (kRadius - 0.5 * sag), 0});
  const Vec3 floor_centre{0, 0, -(R + kRadius - sag)};
  p.add(1, R, kDensity, floor_centre);
  const double dt = kSphereFloorTime / 50;
  Simulation sim(std::move(p), open_space(), cp, dt, kSkin);
  sim.set_gravity({0, 0, -kGravity});
  RollingRun out;
  const long steps = std::lround(t_total / dt), ref_step = std::lround(t_ref / dt);
  for (long s = 1; s <= steps; ++s) {
    sim.step();
    Particles& q = sim.particles();
    q.x[1] = floor_centre;  // the floor stays put (it would fall under gravity)
    q.v[1] = {};
    q.w[1] = {};
    if (out.t_stop < 0 && q.v[0].x <= 0) out.t_stop = sim.time();
    if (s == ref_step) out.v_at_t_ref = q.v[0].x;
  }
  const Particles& q = sim.particles();
  out.x_final = q.x[0].x;
  out.v_final = norm(q.v[0]);
  out.w_final = norm(q.w[0]) * kRadius;
  return out;
}

TEST(RollingResistance, StopsRollingSphereAtAnalyticDistance) {
  constexpr double kMuR = 0.05, kV0 = 0.05, kGravity = 1.0;
  const double a_eff_over_r = 1000.0 / 1001.0;
  const double decel = 5.0 / 7.0 * kMuR * kGravity * a_eff_over_r;
  const double t_stop = kV0 / decel, x_stop = kV0 * kV0 / (2 * decel);
  const RollingRun r = roll(kMuR, kV0, t_stop, 3 * t_stop);
  std::printf("[rolling resistance] stop time %.4f (analytic %.4f), distance %.5f (analytic %.5f), "
              "final |v|/v0 %.2e, |w| r/v0 %.2e\n",
              r.t_stop, t_stop, r.x_final, x_stop, r.v_final / kV0, r.w_final / kV0);
  // Measured: 0.3 % (stop time, first v_x <= 0) and 0.03 % (distance).
  EXPECT_NEAR(r.t_stop, t_stop, 1e-2 * t_stop);
  EXPECT_NEAR(r.x_final, x_stop, 2e-3 * x_stop);
  EXPECT_LT(r.v_final, 1e-3 * kV0);  // at rest, held by the rolling spring
  EXPECT_LT(r.w_final, 1e-3 * kV0);
}

TEST(RollingResistance, WithoutItTheSphereKeepsRolling) {
  constexpr double kV0 = 0.05, kGravity = 1.0;
  const double t_ref = kV0 / (5.0 / 7.0 * 0.05 * kGravity);  // stopping time of the test above
  const RollingRun r = roll(0.0, kV0, t_ref, t_ref);
  // Rolling without slip off the top of the floor sphere, the slope x / (R + r) accelerates the
  // sphere at (5/7) g x / (R + r): v = v0 (1 + (5/7) g t^2 / (2 (R + r))) to leading order.
  const double v_expected = kV0 * (1 + 5.0 / 7.0 * kGravity * t_ref * t_ref / (2 * 1001 * kRadius));
  std::printf("[no rolling resistance] v(t_ref)/v0 = %.6f (rolling on the curved floor: %.6f)\n",
              r.v_at_t_ref / kV0, v_expected / kV0);
  EXPECT_NEAR(r.v_at_t_ref, kV0, 1e-2 * kV0);               // no loss
  EXPECT_NEAR(r.v_at_t_ref, v_expected, 2e-5 * kV0);       // and no slip
}

// =============================================================================================
// 4. Hysteretic normal law (Luding 2008), called directly: loading k1, unloading/reloading
//    k2 (delta - delta0), k2 = k1 + (k2max - k1) delta_max / delta*, delta0 = (1 - k1/k2) delta_max,
//    cohesive branch -kc delta.
// =============================================================================================

namespace {

// Where an unloading ramp's force first reaches zero: the line through the last two positive
// samples, extrapolated to f = 0 (below the zero the force is clamped, so no interpolation).
class ZeroFinder {
 public:
  void add(double d, double f) {
    if (zero_ < 0 && f <= 0 && have_two_) zero_ = d1_ - f1_ * (d0_ - d1_) / (f0_ - f1_);
    if (f > 0) {
      have_two_ = have_one_;
      have_one_ = true;
      d0_ = d1_, f0_ = f1_, d1_ = d, f1_ = f;
    }
  }
  double zero() const { return zero_; }

 private:
  bool have_one_ = false, have_two_ = false;
  double d0_ = 0, f0_ = 0, d1_ = 0, f1_ = 0, zero_ = -1;
};

struct Hysteretic {
  static constexpr double k1 = 1e4, k2max = 5 * k1, phi_f = 0.05;
  ContactParams cp;
  ContactHistory h;
  explicit Hysteretic(double kc = 0) {
    cp.normal.k1 = k1;
    cp.normal.k2max = k2max;
    cp.normal.phi_f = phi_f;
    cp.normal.kc = kc;
  }
  // delta* = k2max / (k2max - k1) phi_f 2 a_eff, with a_eff = r/2 for equal spheres
  static double delta_star() { return k2max / (k2max - k1) * phi_f * 2 * (0.5 * kRadius); }
  double force(double delta) { return HystereticNormal::force(pair_input(delta), h, cp); }
  // Moves the overlap linearly from a to b in n steps, calling check(delta, f) at each.
  template <class Check>
  void ramp(double a, double b, int n, Check&& check) {
    for (int s = 1; s <= n; ++s) {
      const double d = a + (b - a) * s / n;
      check(d, force(d));
    }
  }
};

double k2_for(double delta_max) {
  const double ds = Hysteretic::delta_star();
  return delta_max >= ds ? Hysteretic::k2max
                         : Hysteretic::k1 + (Hysteretic::k2max - Hysteretic::k1) * delta_max / ds;
}

}  // namespace

TEST(HystereticNormal, LoadUnloadReloadCycle) {
  Hysteretic law;
  const double k1 = Hysteretic::k1, dmax = 0.4 * Hysteretic::delta_star();
  const double tol = 1e-12 * k1 * dmax;
  // Virgin loading along k1 delta.
  law.ramp(0, dmax, 100, [&](double d, double f) { EXPECT_NEAR(f, k1 * d, tol); });
  EXPECT_DOUBLE_EQ(law.h.max_overlap, dmax);

  const double k2 = k2_for(dmax), delta0 = (1 - k1 / k2) * dmax;
  EXPECT_NEAR(k2, 2.6 * k1, 1e-9 * k1);
  // Unloading along k2 (delta - delta0) down to the plastic overlap, then no force (kc = 0).
  ZeroFinder zero;
  zero.add(dmax, law.force(dmax));
  law.ramp(dmax, 0, 1000, [&](double d, double f) {
    EXPECT_NEAR(f, std::max(0.0, k2 * (d - delta0)), tol) << "delta = " << d;
    zero.add(d, f);
  });
  EXPECT_NEAR(zero.zero(), delta0, 1e-9 * dmax);
  EXPECT_DOUBLE_EQ(law.h.max_overlap, dmax);  // unloading does not touch delta_max

  // The stored elastic energy on the unloading branch is the work recovered by unloading.
  const ContactInput at_max = pair_input(dmax);
  EXPECT_NEAR(HystereticNormal::elastic_energy(at_max, law.h, law.cp),
              0.5 * k2 * (dmax - delta0) * (dmax - delta0), 1e-12 * k1 * dmax * dmax);

  // Reloading retraces k2 up to the loading branch, which it meets at delta_max ...
  law.ramp(0, dmax, 1000, [&](double d, double f) {
    EXPECT_NEAR(f, std::max(0.0, k2 * (d - delta0)), tol) << "delta = " << d;
  });
  EXPECT_NEAR(law.force(dmax), k1 * dmax, tol);
  // ... then continues along k1 delta, and delta_max grows with it.
  const double dmax2 = 0.8 * Hysteretic::delta_star();
  law.ramp(dmax, dmax2, 100, [&](double d, double f) { EXPECT_NEAR(f, k1 * d, tol); });
  EXPECT_DOUBLE_EQ(law.h.max_overlap, dmax2);
  // The new unloading branch is stiffer, k2 = k1 + 4 k1 * 0.8.
  const double step = 1e-3 * dmax2;
  const double slope = (law.force(dmax2) - law.force(dmax2 - step)) / step;
  EXPECT_NEAR(slope, 4.2 * k1, 1e-6 * k1);
}

TEST(HystereticNormal, BeyondDeltaStarUnloadsWithK2max) {
  Hysteretic law;
  const double k1 = Hysteretic::k1, dmax = 2 * Hysteretic::delta_star();
  law.ramp(0, dmax, 100, [&](double d, double f) { EXPECT_NEAR(f, k1 * d, 1e-12 * k1 * dmax); });
  const double delta0 = (1 - k1 / Hysteretic::k2max) * dmax;  // = 0.8 delta_max
  ZeroFinder zero;
  zero.add(dmax, law.force(dmax));
  law.ramp(dmax, 0, 1000, [&](double d, double f) {
    EXPECT_NEAR(f, std::max(0.0, Hysteretic::k2max * (d - delta0)), 1e-12 * k1 * dmax);
    zero.add(d, f);
  });
  EXPECT_NEAR(zero.zero(), 0.8 * dmax, 1e-9 * dmax);
}

TEST(HystereticNormal, CohesiveBranchBoundsTension) {
  const double kc = 0.5 * Hysteretic::k1;
  Hysteretic law(kc);
  const double k1 = Hysteretic::k1, dmax = 0.4 * Hysteretic::delta_star();
  law.ramp(0, dmax, 100, [&](double d, double f) { EXPECT_NEAR(f, k1 * d, 1e-12 * k1 * dmax); });
  const double k2 = k2_for(dmax), delta0 = (1 - k1 / k2) * dmax;
  // The unloading line meets -kc delta at delta_min = k2 delta0 / (k2 + kc): largest tension.
  const double delta_min = k2 * delta0 / (k2 + kc), f_min = -kc * delta_min;
  double lowest = 0, at = 0;
  const int n = 20000;
  law.ramp(dmax, 0, n, [&](double d, double f) {
    EXPECT_NEAR(f, std::max(k2 * (d - delta0), -kc * d), 1e-12 * k1 * dmax);
    if (f < lowest) { lowest = f; at = d; }
  });
  const double resolution = dmax / n;
  EXPECT_NEAR(lowest, f_min, k2 * resolution);
  EXPECT_NEAR(at, delta_min, resolution);
  EXPECT_LT(lowest, 0.0);
  EXPECT_NEAR(law.force(0.0), 0.0, 1e-12 * k1 * dmax);  // tension vanishes as delta -> 0
}

// =============================================================================================
// 5. Torsion and rolling resistance, called directly through the composed law: the torques
//    oppose the relative twist / rolling, grow like a spring, saturate at mu a_eff |f_n|, and
//    the spring after slip stays consistent with the saturated torque (no jump on reversal).
// =============================================================================================

TEST(TorsionResistance, OpposesRelativeSpinAndSaturates) {
  using Law = ContactLaw<LinearNormal, CoulombSpringTangential, NoRolling, TorsionSpring>;
  ContactParams cp;
  cp.normal.k1 = cp.normal.k2max = 1e4;
  cp.tangential.k = 0.286e4;
  cp.tangential.mu_s = cp.tangential.mu_d = 0.5;
  cp.torsion.k = 0.2e4;
  cp.torsion.mu = 0.1;
  const double r_i = 0.5, r_j = 0.35, a = r_i * r_j / (r_i + r_j), dt = 1e-5, omega = 2.0;
  ContactInput c = pair_input(1e-3, r_i, r_j, dt);
  c.w_i = {omega, 0, 0};  // spins about the normal, in opposite senses
  c.w_j = {-0.5 * omega, 0, 0};
  const double v_twist = a * 1.5 * omega;  // a n.(w_i - w_j)
  const double fn = cp.normal.k1 * c.overlap;
  const double limit = cp.torsion.mu * a * fn;
  const int n_elastic = static_cast<int>(limit / (a * cp.torsion.k * dt * v_twist));
  ASSERT_GT(n_elastic, 10);

  ContactHistory h;
  double tq = 0;
  for (int s = 1; s <= 3 * n_elastic; ++s) {
    const PairForce pf = Law::evaluate(c, h, cp);
    tq = pf.torque_i.x;
    // Pure twist: no tangential force, the torques are along n and opposite on i and j.
    EXPECT_NEAR(norm(pf.force - fn * c.n), 0, 1e-12 * fn);
    EXPECT_EQ(pf.torque_i.y, 0);
    EXPECT_EQ(pf.torque_i.z, 0);
    EXPECT_DOUBLE_EQ(pf.torque_j.x, -tq);
    const double spring_torque = a * cp.torsion.k * s * dt * v_twist;
    EXPECT_NEAR(tq, -std::min(spring_torque, limit), 1e-9 * limit) << "call " << s;
  }
  EXPECT_NEAR(tq, -limit, 1e-12 * limit);  // saturated, opposing w_i - w_j

  // Reversing the relative spin: the torque relaxes from the limit by one spring increment per
  // call (the spring was cut back to the Coulomb limit, not left stretched) ...
  std::swap(c.w_i, c.w_j);
  const double dtq = a * cp.torsion.k * dt * v_twist;
  for (int s = 1; s <= 5; ++s) {
    tq = Law::evaluate(c, h, cp).torque_i.x;
    EXPECT_NEAR(tq, -limit + s * dtq, 1e-9 * limit) << "call " << s;
  }
  // ... and saturates at the opposite limit.
  for (int s = 0; s < 3 * n_elastic; ++s) tq = Law::evaluate(c, h, cp).torque_i.x;
  EXPECT_NEAR(tq, limit, 1e-12 * limit);

  // The limit follows |f_n|: halving the overlap halves the saturated torque.
  c.overlap *= 0.5;
  tq = Law::evaluate(c, h, cp).torque_i.x;
  EXPECT_NEAR(tq, 0.5 * limit, 1e-12 * limit);
}

TEST(RollingResistanceLaw, OpposesRelativeRollingAndSaturates) {
  using Law = ContactLaw<LinearNormal, NoTangential, RollingSpring, NoTorsion>;
  ContactParams cp;
  cp.normal.k1 = cp.normal.k2max = 1e4;
  cp.rolling.k = 0.1e4;
  cp.rolling.mu = 0.05;
  const double r_i = 0.5, r_j = 0.35, a = r_i * r_j / (r_i + r_j), dt = 1e-5, omega = 3.0;
  ContactInput c = pair_input(1e-3, r_i, r_j, dt);
  c.w_i = {0, omega, 0};  // i rolls about y over j (normal along x)
  const double fn = cp.normal.k1 * c.overlap, limit = cp.rolling.mu * a * fn;
  const int n_elastic = static_cast<int>(limit / (a * a * cp.rolling.k * dt * omega));
  ASSERT_GT(n_elastic, 10);
  ContactHistory h;
  Vec3 tq;
  for (int s = 1; s <= 3 * n_elastic; ++s) {
    const PairForce pf = Law::evaluate(c, h, cp);
    tq = pf.torque_i;
    EXPECT_DOUBLE_EQ(pf.torque_j.y, -tq.y);
    // Spring phase: torque a^2 k_r * (rotation angle) against w_i.
    EXPECT_NEAR(tq.y, -std::min(a * a * cp.rolling.k * s * dt * omega, limit), 1e-9 * limit);
  }
  EXPECT_NEAR(tq.y, -limit, 1e-12 * limit);
  EXPECT_EQ(tq.x, 0);
  EXPECT_EQ(tq.z, 0);
  // Rolling j over i the same way is the same relative rolling with the opposite sign.
  c.w_j = 2.0 * c.w_i;
  for (int s = 0; s < 6 * n_elastic; ++s) tq = Law::evaluate(c, h, cp).torque_i;
  EXPECT_NEAR(tq.y, limit, 1e-12 * limit);
}

// The slip velocity at the contact point comes from the spins: spheres that turn like meshing
// gears (equal surface speeds at the contact) do not slip; spinning the other way they slip at
// twice the surface speed, and the friction torques oppose both spins.
TEST(TangentialLaw, ContactPointSlipFromSpins) {
  using Law = ContactLaw<LinearNormal, CoulombSpringTangential, NoRolling, NoTorsion>;
  ContactParams cp;
  cp.normal.k1 = cp.normal.k2max = 1e4;
  cp.tangential.k = 0.286e4;
  cp.tangential.mu_s = cp.tangential.mu_d = 0.5;
  const double r_i = 0.5, r_j = 0.35, omega = 2.0, dt = 1e-5;
  ContactInput c = pair_input(1e-3, r_i, r_j, dt);  // n = +x: i sits at +x of j
  c.w_i = {0, 0, omega};
  // Gears: both surfaces move at -arm_i omega y at the contact point (mid-overlap).
  c.w_j = {0, 0, -omega * c.arm_i() / c.arm_j()};
  ContactHistory h;
  PairForce pf = Law::evaluate(c, h, cp);
  EXPECT_NEAR(norm(Law::tangential_velocity(c)), 0, 1e-15);
  EXPECT_NEAR(norm(pf.torque_i) + norm(pf.torque_j), 0, 1e-15);

  c.w_j = -1.0 * c.w_j;  // now j's surface moves at +r_i omega y: slip of i relative to j
  h = ContactHistory{};
  const Vec3 v_t = Law::tangential_velocity(c);
  EXPECT_NEAR(v_t.y, -2 * c.arm_i() * omega, 1e-14);
  EXPECT_NEAR(v_t.x, 0, 1e-15);
  EXPECT_NEAR(v_t.z, 0, 1e-15);
  pf = Law::evaluate(c, h, cp);
  EXPECT_NEAR(pf.force.y, cp.tangential.k * dt * 2 * c.arm_i() * omega, 1e-12);  // spring, not slipping
  EXPECT_LT(dot(pf.torque_i, c.w_i), 0);
  EXPECT_LT(dot(pf.torque_j, c.w_j), 0);
}

// The tangential law with a pure Coulomb dashpot (k = 0, gamma > 0, which
// TangentialParams::active() accepts) must stay finite when it slips.
TEST(TangentialLaw, ViscousCoulombWithoutSpringStaysFinite) {
  using Law = ContactLaw<LinearNormal, CoulombSpringTangential, NoRolling, NoTorsion>;
  ContactParams cp;
  cp.normal.k1 = cp.normal.k2max = 1e4;
  cp.tangential.k = 0;
  cp.tangential.gamma = 50;
  cp.tangential.mu_s = cp.tangential.mu_d = 0.3;
  ASSERT_TRUE(cp.tangential.active());
  ContactInput c = pair_input(1e-3);
  c.v_rel = {0, 1.0, 0};  // gamma v = 50 > mu f_n = 3: slipping
  const double fn = cp.normal.k1 * c.overlap;
  ContactHistory h;
  for (int s = 0; s < 3; ++s) {
    const PairForce pf = Law::evaluate(c, h, cp);
    EXPECT_NEAR(pf.force.y, -0.3 * fn, 1e-12 * fn) << "call " << s;
    EXPECT_TRUE(std::isfinite(norm(h.tangential_spring))) << "call " << s;
  }
}

// =============================================================================================
// 6. select_contact_law composes only the parts whose parameters are on.
// =============================================================================================

namespace {
template <class Expected>
bool selects(const ContactParams& p) {
  return select_contact_law(p, [](auto law) { return std::is_same_v<decltype(law), Expected>; });
}
}  // namespace

TEST(SelectContactLaw, PicksThePartsThatAreOn) {
  ContactParams p;
  p.normal.k1 = p.normal.k2max = 1e4;
  EXPECT_TRUE((selects<ContactLaw<LinearNormal, NoTangential, NoRolling, NoTorsion>>(p)));
  static_assert(!ContactLaw<LinearNormal, NoTangential, NoRolling, NoTorsion>::has_tangential);

  p.tangential.k = 1e3;  // a spring without a Coulomb coefficient is no friction
  EXPECT_TRUE((selects<ContactLaw<LinearNormal, NoTangential, NoRolling, NoTorsion>>(p)));
  p.tangential.mu_s = p.tangential.mu_d = 0.5;
  EXPECT_TRUE((selects<ContactLaw<LinearNormal, CoulombSpringTangential, NoRolling, NoTorsion>>(p)));

  p.rolling.k = 1e3;  // mu_r = 0: no rolling resistance
  EXPECT_TRUE((selects<ContactLaw<LinearNormal, CoulombSpringTangential, NoRolling, NoTorsion>>(p)));
  p.rolling.mu = 0.1;
  EXPECT_TRUE(
      (selects<ContactLaw<LinearNormal, CoulombSpringTangential, RollingSpring, NoTorsion>>(p)));
  p.rolling.k = 0;  // a rolling dashpot alone is also resistance
  p.rolling.gamma = 1;
  EXPECT_TRUE(
      (selects<ContactLaw<LinearNormal, CoulombSpringTangential, RollingSpring, NoTorsion>>(p)));

  p.torsion.gamma = 1;  // mu_o = 0: no torsion
  EXPECT_TRUE(
      (selects<ContactLaw<LinearNormal, CoulombSpringTangential, RollingSpring, NoTorsion>>(p)));
  p.torsion.mu = 0.1;
  EXPECT_TRUE(
      (selects<ContactLaw<LinearNormal, CoulombSpringTangential, RollingSpring, TorsionSpring>>(p)));

  p.normal.k2max = 5 * p.normal.k1;  // k2max > k1: hysteretic
  EXPECT_TRUE(
      (selects<ContactLaw<HystereticNormal, CoulombSpringTangential, RollingSpring, TorsionSpring>>(p)));
  p.tangential.mu_s = 0;
  p.rolling.mu = 0;
  EXPECT_TRUE((selects<ContactLaw<HystereticNormal, NoTangential, NoRolling, TorsionSpring>>(p)));
}

// =============================================================================================
// 7. Conservation: in a binary collision with spin, friction, rolling and torsion resistance
//    (and a hysteretic, cohesive normal law), total momentum sum m v and total angular momentum
//    about the origin sum (x x m v + I w) are conserved to round-off. The pair forces are equal
//    and opposite, and the pair torques plus the moments of the pair forces cancel.
// =============================================================================================

namespace {

struct Totals { Vec3 momentum, angular; };

Totals totals(const Particles& p) {
  Totals t;
  for (std::size_t i = 0; i < p.n_owned; ++i) {
    t.momentum += p.mass[i] * p.v[i];
    t.angular += p.mass[i] * cross(p.x[i], p.v[i]) + (1.0 / p.inv_inertia[i]) * p.w[i];
  }
  return t;
}

struct ConservationError { double momentum = 0, angular = 0; };

// Largest deviations over all steps of a glancing collision, relative to m |v_rel| and
// m |v_rel| (r_0 + r_1).
ConservationError conservation_error(const ContactParams& cp) {
  constexpr double r0 = 0.5, r1 = 0.35, rho1 = 2.5;
  Particles p;
  p.add(0, r0, kDensity, {0.1, -0.2, 0.3}, {0.02, 0.004, -0.003}, {0.3, -0.7, 0.5});
  p.add(1, r1, rho1, {0.1 + 0.86, -0.2 + 0.3, 0.3 + 0.1}, {-0.015, -0.002, 0.001},
        {-0.4, 0.2, 0.9});
  const double v_rel = norm(p.v[0] - p.v[1]);
  const double p_scale = p.mass[0] * v_rel, l_scale = p_scale * (r0 + r1);
  const double m_eff = p.mass[0] * p.mass[1] / (p.mass[0] + p.mass[1]);
  const double dt = 2.0 * std::numbers::pi * std::sqrt(m_eff / cp.normal.k1) / 50;
  Simulation sim(std::move(p), open_space(), cp, dt, kSkin);
  sim.initialise();
  const Totals start = totals(sim.particles());
  ConservationError err;
  bool touched = false;
  for (int s = 0; s < 6000; ++s) {
    sim.step();
    touched = touched || overlap_of(sim.particles(), 0, 1) > 0;
    const Totals now = totals(sim.particles());
    err.momentum = std::max(err.momentum, norm(now.momentum - start.momentum) / p_scale);
    err.angular = std::max(err.angular, norm(now.angular - start.angular) / l_scale);
  }
  EXPECT_TRUE(touched) << "the spheres never met";
  return err;
}

ContactParams all_parts_on() {
  ContactParams cp;
  cp.normal.k1 = 1e4;
  cp.normal.k2max = 3e4;
  cp.normal.kc = 0.2e4;
  cp.normal.phi_f = 0.05;
  cp.normal.gamma = 20;
  cp.tangential.k = 0.286e4;
  cp.tangential.gamma = 5;
  cp.tangential.mu_s = 0.5;
  cp.tangential.mu_d = 0.4;
  cp.rolling.k = 0.1e4;
  cp.rolling.gamma = 2;
  cp.rolling.mu = 0.1;
  cp.torsion.k = 0.1e4;
  cp.torsion.gamma = 2;
  cp.torsion.mu = 0.1;
  return cp;
}

}  // namespace

TEST(Conservation, RollingAndTorsionResistanceConserveMomenta) {
  ContactParams cp = all_parts_on();
  cp.tangential.mu_s = cp.tangential.mu_d = 0;  // no sliding friction: resistance torques only
  const ConservationError err = conservation_error(cp);
  std::printf("[conservation, no friction] max rel. deviation: momentum %.2e  angular %.2e\n",
              err.momentum, err.angular);
  EXPECT_LT(err.momentum, 1e-13);
  EXPECT_LT(err.angular, 1e-12);
}

TEST(Conservation, FrictionalCollisionConservesMomenta) {
  const ConservationError err = conservation_error(all_parts_on());
  std::printf("[conservation, friction] max rel. deviation: momentum %.2e  angular %.2e\n",
              err.momentum, err.angular);
  EXPECT_LT(err.momentum, 1e-13);
  // The moment of the tangential force about the origin is balanced by the contact torques only
  // if the lever arms sum to the centre distance |x_i - x_j| = r_i + r_j - delta; with the arms
  // r_i, r_j the torque balance misses delta n x f_t per contact (relative error ~ mu delta / d).
  EXPECT_LT(err.angular, 1e-12) << "contact torques use lever arms r_i, r_j instead of arms "
                                   "that sum to |x_i - x_j| (see contact_law.hpp)";
}

// =============================================================================================
// Hard case e -> 0: a nearly critically damped dashpot. The scene's default time step obeys
// the explicit-dashpot limit dt <= 0.2 m_eff / gamma_n as well as t_c/50, and at that step the
// collision keeps its tiny restitution and loses energy monotonically.
// =============================================================================================

TEST(NormalCollision, NearlyOverdampedContactAtTheSceneTimeStep) {
  for (double e : {0.01, 0.001}) {
    Config cfg = Config::from_string("[particles]\ncount = 64\nmean_diameter = 1\npolydispersity = 1\ndensity = 1\n"
                                     "[contact]\nstiffness = 1e4\nfriction = 0\nrestitution = " + format_number(e) +
                                     "\n[run]\nstrain = 4\n", {}, "overdamped.toml");
    const SceneConfig s = read_scene_config(cfg);
    const double meff = kPairMass, gamma = s.contact.normal.gamma;
    EXPECT_LE(s.dt, 0.2 * meff / gamma * (1 + 1e-12));
    EXPECT_LE(s.dt, 0.02 * s.derived.contact_time_mean * (1 + 1e-12));
    const double e_exact = restitution(s.contact.normal.k1, gamma, meff);
    const Collision c = collide(head_on_pair(5e-3, 3.3 * s.dt), s.contact, s.dt);
    ASSERT_TRUE(c.ended);
    const double e_meas = -relative_normal_speed(c.after) / relative_normal_speed(c.before);
    std::printf("[overdamped] e = %.3g: dt/t_c = %.4f, measured e = %.3g (exact %.3g)\n", e,
                s.dt / s.derived.contact_time_mean, e_meas, e_exact);
    // For e -> 0 the relative error of e means nothing; the absolute one (a fraction of the
    // approach speed) is what matters: the e = 0.804 collision at t_c/50 is off by 4.1e-4.
    // Measured: 4e-4 (e = 0.01, dt = t_c/50), 2.6e-4 (e = 0.001, dt = t_c/69 set by the dashpot limit).
    EXPECT_NEAR(e_meas, e_exact, 5e-4);
    EXPECT_GE(e_meas, 0.0);
    // The energy falls at every step of the contact (an explicit dashpot beyond its stability
    // limit would pump energy in and out).
    ASSERT_GT(c.energy.size(), 10u);
    const double e0 = 0.5 * (2 * kMass) * 5e-3 * 5e-3;  // two spheres at 5e-3 each
    for (std::size_t k = 1; k < c.energy.size(); ++k)
      ASSERT_LE(c.energy[k], c.energy[k - 1]) << "e = " << e << ": the energy rose at step " << k << " of the contact";
    EXPECT_LT(c.energy.front(), e0);
    EXPECT_LT(c.energy.back(), 1e-3 * e0);  // e^2 ~ 1e-4 of it leaves as kinetic energy
  }
}
