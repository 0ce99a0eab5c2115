// Wall torque of the split-bottom cell: the torque about the axis that the grains exert on the
// fixed and on the rotating walls must be exactly what the grains' angular momentum about the
// axis loses (gravity has no torque about z, pair forces cancel pair by pair, also through
// the wedge's rotated images; velocity Verlet changes the momentum by the trapezoid rule).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "boundaries/walls.hpp"
#include "cases/split_bottom/split_bottom.hpp"
#include "core/config.hpp"
#include "engine/simulation.hpp"

using namespace rheodem;

namespace {

constexpr double kOmega = 2 * std::numbers::pi * 2;  // 2 rev/s: a strong drag in a short run

// A small, coarse cell: 300 grains of 3.3 mm in a 30 degree wedge, R = 25 / 45 / 60 mm,
// friction 0.3 so that the walls drag the grains hard.
SplitBottomConfig small_cell() {
  Config cfg = Config::from_string(R"(
[scene]
type = "split_bottom"
seed = 4
[particles]
mean_diameter = 3.3e-3
density = 2000
count = 300
[contact]
stiffness = 100
restitution = 0.469
friction = 0.3
[time]
dt_over_tc = 0.039
[geometry]
inner_radius = 0.025
split_radius = 0.045
outer_radius = 0.060
)", {});
  SplitBottomConfig c = read_split_bottom_config(cfg);
  c.quiet = true;
  return c;
}

// Angular momentum about z of the free grains (wall particles have no inverse mass).
double grain_angular_momentum(const Simulation& sim) {
  const Particles& p = sim.particles();
  double L = 0;
  for (std::size_t i = 0; i < p.n_owned; ++i)
    if (motion_of(p, i) == Motion::free)
      L += p.mass[i] * (p.x[i].x * p.v[i].y - p.x[i].y * p.v[i].x) + p.w[i].z / p.inv_inertia[i];
  return L;
}

struct Balance {
  double dL = 0;          // change of the grains' angular momentum
  WallTorques integral;   // time integrals of the torques on the walls
  WallTorques mean;       // take_mean over the same time
  double elapsed = 0;
};

// Lets the grains fall onto the floor, starts the rotation and measures for `steps` steps.
Balance measure_balance(Simulation& sim, const std::shared_ptr<SmoothWalls>& walls, const std::function<void()>& rotate) {
  sim.run(1500);  // grains at 25% fall onto the floor and pile up (about 0.08 s)
  rotate();
  auto meter = std::make_shared<WallTorqueMeter>(walls, sim);
  sim.add_observer(meter);
  const double L0 = grain_angular_momentum(sim), t0 = sim.time();
  sim.run(2500);
  Balance b;
  b.dL = grain_angular_momentum(sim) - L0;
  b.integral = meter->integral();
  b.elapsed = sim.time() - t0;
  b.mean = meter->take_mean(sim);
  return b;
}

void expect_balance(const Balance& b) {
  const double scale = std::abs(b.integral.fixed) + std::abs(b.integral.rotating);
  ASSERT_GT(scale, 0);
  EXPECT_NEAR((b.dL + b.integral.fixed + b.integral.rotating) / scale, 0, 1e-10)
      << "dL = " << b.dL << ", torque integrals fixed " << b.integral.fixed << ", rotating " << b.integral.rotating;
  // The rotating walls drive the grains (the grains push back on them), the grains drag the fixed ones along.
  EXPECT_LT(b.integral.rotating, 0);
  EXPECT_GT(b.integral.fixed, 0);
  EXPECT_NEAR(b.mean.fixed * b.elapsed, b.integral.fixed, 1e-12 * scale);
  EXPECT_NEAR(b.mean.rotating * b.elapsed, b.integral.rotating, 1e-12 * scale);
}

}  // namespace

TEST(WallTorque, RoughAndSmoothWallTorquesBalanceTheGrainsAngularMomentum) {
  const SplitBottomConfig c = small_cell();
  SplitBottomSetup s = build_split_bottom(c);
  const Balance b = measure_balance(s.sim, s.walls, [&] { start_rotation(s, kOmega); });
  expect_balance(b);
}

// Without the rough layers the grains touch only the smooth walls: their reaction torques alone
// must balance the grains' angular momentum.
TEST(WallTorque, SmoothWallTorquesAloneBalanceTheGrainsAngularMomentum) {
  const SplitBottomConfig c = small_cell();
  Particles p;
  const double z_hi = 0.03;
  insert_grains(p, c, c.count, 0.0, z_hi, c.common.seed);
  Simulation sim(std::move(p), split_bottom_cell(c, z_hi), c.common.contact, c.common.dt, c.common.skin);
  sim.set_gravity({0, 0, -c.gravity});
  auto walls = std::make_shared<SmoothWalls>(
      c.common.contact, std::vector<CylinderWall>{{c.inner_radius, false, 0.0}, {c.outer_radius, true, 0.0}},
      std::vector<SplitFloor>{{0.0, c.split_radius, 0.0, 0.0}});
  sim.add_force_contribution(walls);
  const Balance b = measure_balance(sim, walls, [&] {
    walls->cylinders()[1].omega = kOmega;
    walls->floors()[0].omega_outer = kOmega;
  });
  expect_balance(b);
}
