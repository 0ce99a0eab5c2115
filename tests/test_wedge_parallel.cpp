// The split-bottom wedge on 2 ranks follows the serial run: rotated images, wall particles that
// rotate through the periodic faces and across the rank boundary, smooth walls and gravity, with the particle set conserved. Run with mpirun -np 2.
#include <gtest/gtest.h>
#include <mpi.h>

#include <cmath>
#include <map>
#include <numbers>
#include <random>

#include "cases/split_bottom/split_bottom.hpp"
#include "tests/contact_setups.hpp"
#include "tests/expect_agree.hpp"
#include "tests/gather_state.hpp"
#include "contact/parameter_helpers.hpp"

using namespace rheodem;

namespace {

SplitBottomConfig small_cell() {
  SplitBottomConfig c;
  ParticleInputs& p = c.common.particles;
  p.mean_diameter = 2.2e-3;
  p.polydispersity = 2;
  p.density = 2000;
  const double meff = test::pair_mass(1.1e-3, 2000);
  c.common.contact = test::linear_contact(100, 0.469, meff, 0.3);  // strong friction: springs matter
  c.common.dt = test::undamped_contact_time(100, meff) / 50;
  c.common.skin = 2.2e-4;
  c.common.seed = 4;
  c.inner_radius = 0.02;
  c.split_radius = 0.045;
  c.outer_radius = 0.06;
  c.opening = std::numbers::pi / 6;
  c.wall_particle_diameter = 2.2e-3;
  c.fill_height = 0.012;
  c.count = grains_for_height(c, c.fill_height);
  c.insertion_volume_fraction = 0.3;
  c.gravity = 9.81;
  return c;
}

}  // namespace

TEST(WedgeParallel, TwoRanksAlongXFollowTheSerialRun) {
  const SplitBottomConfig c = small_cell();
  auto make = [&](Domain dom) {
    SplitBottomSetup s = build_split_bottom(c, dom);
    // Agitate the grains so that they collide at once, also through the periodic faces.
    std::mt19937_64 rng(9);
    std::normal_distribution<double> g(0.0, 0.2);
    Particles& p = s.sim.particles();
    std::map<std::int64_t, Vec3> kick;
    for (std::int64_t id = 0; id < s.wall_particles + c.count; ++id) kick[id] = {g(rng), g(rng), g(rng)};
    for (std::size_t i = 0; i < p.n_owned; ++i)
      if (motion_of(p, i) == Motion::free) p.v[i] = kick[p.id[i]];
    start_rotation(s, 2 * std::numbers::pi * 2.0);  // fast, so wall particles cross faces and ranks
    return s;
  };
  SplitBottomSetup serial = make(Domain{});
  SplitBottomSetup parallel = make(Domain(MPI_COMM_WORLD, {2, 1, 1}));
  const long n = serial.sim.global_count();
  EXPECT_EQ(parallel.sim.global_count(), n);
  for (int s = 0; s < 400; ++s) {
    serial.sim.step();
    parallel.sim.step();
    ASSERT_EQ(parallel.sim.global_count(), n) << "step " << s;
  }
  const auto a = rheodem::test::gather_state(serial.sim), b = rheodem::test::gather_state(parallel.sim);
  EXPECT_TRUE(rheodem::test::states_agree(a, b, 1e-10));
  EXPECT_GT(serial.sim.neighbors().n_rebuilds(), 3u);
}
