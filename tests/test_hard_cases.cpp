// Hard cases of issue 8: the code must run stably where the physics gets hard (no NaN,
// particles conserved, stress control converged) or refuse with a clear error. Each test
// prints what it measured; docs/validation.md collects the table (bench/hard_cases runs the
// larger versions).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "boundaries/stress_control.hpp"
#include "cases/packing.hpp"
#include "cases/simple_shear/simple_shear.hpp"
#include "contact/parameter_helpers.hpp"
#include "core/config.hpp"
#include "cases/scene_config.hpp"
#include "engine/simulation.hpp"
#include "tests/contact_setups.hpp"

using namespace rheodem;

namespace {

// A small stress-controlled scene (Table 1 contact law, SI-like units of the default scene).
std::string small_scene(long count, double I, double p_star, double strain) {
  const double min_strain = 0.3 * strain, window = 0.6 * strain;
  return "[scene]\ntype = \"simple_shear\"\nseed = 5\n[particles]\ncount = " + std::to_string(count) +
         "\nmean_diameter = 2.2\ndensity = 2000\n[contact]\nstiffness = 1e8\nrestitution = 0.804\nfriction = 0.01\n"
         "[shear]\ninertial_number = " + format_number(I) + "\np_star = " + format_number(p_star) +
         "\n[run]\nstrain = " + format_number(strain) + "\n[steady]\nmin_strain = " + format_number(min_strain) +
         "\nwindow_strain = " + format_number(window) +
         "\n[output]\nquiet = true\nsnapshot_strain = 0\ntime_series_strain = " + format_number(strain / 300) + "\n";
}

struct SceneRun {
  SceneConfig scene;
  SimpleShearResult result;
};

SceneRun run_scene(const std::string& toml, const std::vector<std::string>& sets = {}) {
  Config cfg = Config::from_string(toml, sets, "hard_case.toml");
  SceneRun r;
  r.scene = read_scene_config(cfg);
  r.result = run_simple_shear(r.scene, nullptr);
  return r;
}

void print_run(const char* name, const SceneRun& r) {
  const SteadyState& s = r.result.steady;
  std::printf("[%s] N=%lld I=%.4g p*=%.4g: sigma_yy/target %.4f +- %.4f, mu %.4f +- %.4f, phi %.4f, C %.3f, "
              "%ld + %ld steps\n", name, static_cast<long long>(r.scene.particles.count), s.I.mean, s.p_star.mean,
              s.sigma_yy.mean / r.scene.pressure, s.sigma_yy.error / r.scene.pressure, s.mu.mean, s.mu.error,
              s.phi.mean, s.C.mean, r.result.preparation_steps, r.result.shear_steps);
}

// Stable: finite, and sigma_yy held at its target within `tolerance` (relative) over the window.
void expect_stable_and_controlled(const SceneRun& r, double tolerance) {
  const SteadyState& s = r.result.steady;
  for (double v : {s.mu.mean, s.phi.mean, s.C.mean, s.sigma_yy.mean, s.pressure.mean}) EXPECT_TRUE(std::isfinite(v));
  EXPECT_NEAR(s.sigma_yy.mean / r.scene.pressure, 1.0, tolerance);
  EXPECT_GT(s.phi.mean, 0.3);
  EXPECT_LT(s.phi.mean, 1.0);  // sum of sphere volumes / V: overlaps count twice, so phi > 0.74 at large p*
}

}  // namespace

// --- polydispersity and size ratio ---------------------------------------------------------

TEST(HardCases, PolydispersityThreeRunsStably) {
  const SceneRun r = run_scene(small_scene(512, 0.05, 0.01, 1.0), {"particles.polydispersity=3.0",
                                                                    "particles.mean_diameter=2.0"});
  print_run("w = 3", r);
  expect_stable_and_controlled(r, 0.05);
}

TEST(HardCases, BidisperseSizeRatioFiveRunsStably) {
  const SceneRun r = run_scene(small_scene(1024, 0.05, 0.01, 0.6),
                               {"particles.distribution=\"bidisperse\"", "particles.size_ratio=5.0",
                                "particles.large_volume_share=0.5"});
  print_run("bidisperse 1:5", r);
  const ParticleInputs& pi = r.scene.particles;
  EXPECT_EQ(pi.large_count, 8);  // 1024 * (1/125) / (1 + 1/125), rounded
  EXPECT_NEAR(pi.d_max() / pi.d_min(), 5.0, 1e-12);
  const double mean = (pi.large_count * pi.d_max() + (pi.count - pi.large_count) * pi.d_min()) / pi.count;
  EXPECT_NEAR(mean, 2.2, 1e-12);  // the number-mean diameter is the one asked for
  expect_stable_and_controlled(r, 0.05);
}

// --- softness ------------------------------------------------------------------------------

TEST(HardCases, LargeOverlapsRunAndOutsideValidityWarns) {
  for (double p_star : {0.1, 0.2}) {
    const SceneRun r = run_scene(small_scene(256, 0.05, p_star, 1.0));
    print_run(p_star > 0.1 ? "p* = 0.2" : "p* = 0.1", r);
    expect_stable_and_controlled(r, 0.05);
    const bool warned = !r.scene.warnings.empty() && r.scene.warnings[0].find("p* = 0.2") != std::string::npos;
    EXPECT_EQ(warned, p_star > 0.1) << "p* = " << p_star;
  }
}

// --- inertial number extremes --------------------------------------------------------------

TEST(HardCases, CollisionalFlowHoldsFluctuatingStress) {
  for (double I : {0.5, 1.0}) {
    const SceneRun r = run_scene(small_scene(256, I, 0.01, 4.0));
    print_run(I > 0.5 ? "I = 1" : "I = 0.5", r);
    // Dilute flow: sigma_yy fluctuates by tens of percent between samples; its mean over the
    // window holds the target within 5 %.
    expect_stable_and_controlled(r, 0.05);
    EXPECT_FALSE(r.scene.warnings.empty());  // I >= 0.5 lies outside the model's validity
  }
}

TEST(HardCases, QuasiStaticFlowNearJamming) {
  const SceneRun r = run_scene(small_scene(256, 1e-4, 0.01, 0.03));
  print_run("I = 1e-4", r);
  expect_stable_and_controlled(r, 0.03);
  EXPECT_GT(r.result.steady.phi.mean, 0.64);  // near random close packing
}

// --- stress control: a loose gas sheared directly, then the target stepped by 10x ----------

TEST(HardCases, LooseGasUnderShearThenTenfoldStressSteps) {
  // Dimensionless units d = 1, rho = 1, k = 1e5, e = 0.804, mu = 0.01; P = p* k / d, p* = 0.01.
  const double k = 1e5, P = 1000, meff = test::pair_mass(0.5, 1.0);
  const ContactParams cp = test::linear_contact(k, 0.804, meff, 0.01);
  const double tc = contact_duration(k, cp.normal.gamma, meff), dt = tc / 50;
  const double rate = 0.05 * std::sqrt(P);  // I = 0.05 at P
  const long steps_per_strain = std::lround(1.0 / (rate * dt));

  Packing gas = random_packing(400, 2.0 / 3.0, 4.0 / 3.0, 1.0, 0.30, 11);
  PeriodicCell cell(gas.box, {true, true, true});
  cell.enable_lees_edwards(rate);
  Simulation sim(std::move(gas.particles), cell, cp, dt, 0.1);
  const double y0 = 0.5 * gas.box.y;
  for (std::size_t i = 0; i < sim.particles().n_owned; ++i) sim.particles().v[i].x = rate * (sim.particles().x[i].y - y0);
  sim.set_streaming_profile(rate);
  auto control = std::make_unique<StressControl>(test::shear_stress_control(P, rate, k, 1, tc), StressControl::Mode::yy);
  StressControl* ctl = control.get();
  sim.add_control(std::move(control));

  // Mean sigma_yy / target over the last `average` strain of a run of `strain`.
  auto run_and_average = [&](double strain, double average) {
    const long n = std::lround(strain * steps_per_strain), tail = std::lround(average * steps_per_strain);
    double sum = 0;
    long samples = 0;
    for (long s = 0; s < n; ++s) {
      sim.step();
      if (s >= n - tail && s % 20 == 0) { sum += sim.measure_stress().stress.m[1][1]; ++samples; }
    }
    return sum / samples / ctl->params().target;
  };
  auto check_particles = [&](const char* phase) {
    const Particles& p = sim.particles();
    ASSERT_EQ(sim.global_count(), 400) << phase;
    std::set<std::int64_t> ids(p.id.begin(), p.id.begin() + p.n_owned);
    EXPECT_EQ(ids.size(), 400u) << phase;
    for (std::size_t i = 0; i < p.n_owned; ++i) ASSERT_TRUE(std::isfinite(norm2(p.x[i]) + norm2(p.v[i]))) << phase;
  };

  const double phi0 = sim.measure_stress().volume_fraction;
  const double gas_ratio = run_and_average(3.0, 1.0);
  const double phi_gas = sim.measure_stress().volume_fraction;
  check_particles("gas under shear");
  ctl->set_target(10 * P);
  const double up_ratio = run_and_average(1.5, 0.5);
  const double phi_up = sim.measure_stress().volume_fraction;
  check_particles("10x up");
  ctl->set_target(P);
  const double down_ratio = run_and_average(2.0, 0.5);
  const double phi_down = sim.measure_stress().volume_fraction;
  check_particles("10x down");
  std::printf("gas phi %.3f -> %.3f at sigma_yy/P %.4f; 10P: phi %.3f, sigma_yy/10P %.4f; back to P: phi %.3f, "
              "sigma_yy/P %.4f\n", phi0, phi_gas, gas_ratio, phi_up, up_ratio, phi_down, down_ratio);
  EXPECT_GT(phi_gas, 0.6);  // the gas has been compressed into a dense flowing packing
  EXPECT_NEAR(gas_ratio, 1.0, 0.05);
  EXPECT_NEAR(up_ratio, 1.0, 0.05);
  EXPECT_GT(phi_up, phi_gas);  // softer contacts squeezed further
  EXPECT_NEAR(down_ratio, 1.0, 0.05);
  EXPECT_NEAR(phi_down, phi_gas, 0.01);  // back to the same state (no memory of the step)
}

// --- a box that would collapse below the halo is refused -----------------------------------

TEST(HardCases, BoxThinnerThanTheHaloIsRefused) {
  Packing gas = random_packing(200, 2.0 / 3.0, 4.0 / 3.0, 1.0, 0.30, 3);
  ContactParams cp;
  cp.normal.k1 = cp.normal.k2max = 1e5;
  Simulation sim(std::move(gas.particles), PeriodicCell(gas.box, {true, true, true}), cp, 1e-4, 0.1);
  try {
    sim.remap_length(1, 2.0);  // two diameters: images would need a second shell
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    const std::string msg = e.what();
    std::printf("refused: %s\n", msg.c_str());
    EXPECT_NE(msg.find("along y"), std::string::npos) << msg;
    EXPECT_NE(msg.find("twice the interaction range"), std::string::npos) << msg;
  }
}

// --- one step across two periodic faces and the sheared face -------------------------------

TEST(HardCases, CornerCrossingInOneStepWrapsEveryFace) {
  // A lone fast sphere at the (+x, +y, +z) corner of a sheared box crosses three faces at
  // once: it re-enters at the (-x, -y, -z) corner, shifted in x by minus the shear offset and
  // with v_x reduced by the velocity jump gamma_dot L_y.
  const Vec3 L{10, 10, 10};
  const double rate = 0.3, dt = 0.01;
  PeriodicCell cell(L, {true, true, true});
  cell.enable_lees_edwards(rate, 2.5);
  Particles p;
  p.add(0, 0.5, 1.0, {9.99, 9.99, 9.99}, {2.0, 3.0, 4.0});
  p.add(1, 0.5, 1.0, {5, 5, 5}, {});  // far away: keeps the box non-trivial
  ContactParams cp;
  cp.normal.k1 = cp.normal.k2max = 1e3;
  Simulation sim(std::move(p), cell, cp, dt, 0.1);
  sim.initialise();
  const double offset = sim.cell().shear_offset();
  sim.step();
  sim.step();  // the second step wraps (rebuild) if the first did not
  const Particles& q = sim.particles();
  ASSERT_EQ(q.n_owned, 2u);
  const std::size_t i = q.id[0] == 0 ? 0 : 1;
  const double t = 2 * dt;
  const double offset_now = std::fmod(offset + rate * L.y * t, L.x);
  const double x_free = 9.99 + 2.0 * t;  // unwrapped free flight (no contact, no gravity)
  const double x_expect = std::fmod(x_free - offset_now + 2 * L.x, L.x);
  EXPECT_NEAR(q.x[i].x, x_expect, 1e-9);
  EXPECT_NEAR(q.x[i].y, 9.99 + 3.0 * t - L.y, 1e-12);
  EXPECT_NEAR(q.x[i].z, 9.99 + 4.0 * t - L.z, 1e-12);
  EXPECT_NEAR(q.v[i].x, 2.0 - rate * L.y, 1e-12);
  EXPECT_NEAR(q.v[i].y, 3.0, 1e-12);
  EXPECT_NEAR(q.v[i].z, 4.0, 1e-12);
}
