// The wedge cell (rotational periodic images through the halo) and the walls of the
// split-bottom cell: rotated images give the same contact physics as no images, angular
// momentum about the axis is conserved, wall particles follow their prescribed motion, and a
// grain resting on a rough or smooth floor sits at the static overlap m g / k.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "boundaries/walls.hpp"
#include "core/wrap.hpp"
#include "cases/split_bottom/erf_fit.hpp"
#include "cases/split_bottom/split_bottom.hpp"
#include "cases/split_bottom/split_bottom_fields.hpp"
#include "contact/parameter_helpers.hpp"
#include "core/config.hpp"
#include "engine/simulation.hpp"
#include "tests/contact_setups.hpp"

using namespace rheodem;

namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kOpening = kPi / 6;  // 30 degrees
constexpr double kRadius = 1.1e-3, kDensity = 2000, kK = 100;

ContactParams split_bottom_contact(double friction = 0.01) {
  return test::linear_contact(kK, 0.469, test::pair_mass(kRadius, kDensity), friction);
}

double contact_time() { return test::undamped_contact_time(kK, test::pair_mass(kRadius, kDensity)); }

PeriodicCell wedge(double opening = kOpening, double reach = 0.12) {
  PeriodicCell cell({reach, reach * std::sin(opening), 0.05}, {false, false, false});
  cell.enable_wedge(opening);
  return cell;
}

Vec3 polar(double r, double phi, double z) { return {r * std::cos(phi), r * std::sin(phi), z}; }

void expect_vec_near(const Vec3& got, const Vec3& want, double tol, const char* what) {
  EXPECT_NEAR(got.x, want.x, tol) << what << ": x";
  EXPECT_NEAR(got.y, want.y, tol) << what << ": y";
  EXPECT_NEAR(got.z, want.z, tol) << what << ": z";
}

// A vector in the local (radial, azimuthal, z) basis at position x: invariant under rotations about z.
Vec3 local(const Vec3& v, const Vec3& x) {
  const double phi = std::atan2(x.y, x.x), c = std::cos(phi), s = std::sin(phi);
  return {c * v.x + s * v.y, -s * v.x + c * v.y, v.z};
}

// Two grains side by side in r, just touching and approaching radially (a contact of about one
// contact time), drifting azimuthally together, with a relative sliding velocity along z and
// spins (given in the local polar frame) that load the tangential spring.
Particles sliding_pair(double phi0) {
  Particles p;
  const double r = 0.05;
  auto global = [&](const Vec3& l) {  // local (radial, azimuthal, z) -> global at phi0
    return Vec3{std::cos(phi0) * l.x - std::sin(phi0) * l.y, std::sin(phi0) * l.x + std::cos(phi0) * l.y, l.z};
  };
  p.add(0, kRadius, kDensity, polar(r, phi0, 0.01), global({0.03, 0.5, 0.01}), global({0, 0, 3}));
  p.add(1, kRadius, kDensity, polar(r + 2 * kRadius - 1e-6, phi0, 0.01), global({-0.03, 0.5, -0.01}),
        global({1, 0, 0}));
  return p;
}

}  // namespace

TEST(Wedge, ImagesRotatePositionVelocitySpinAndForcesBack) {
  const PeriodicCell cell = wedge();
  const Vec3 x = polar(0.05, 0.01, 0.02), v{1, 2, 3}, w{-1, 0.5, 2};
  const Image up{0, 0, 0, 1};
  EXPECT_NEAR(cell.volume(), 0.5 * kOpening * 0.12 * 0.12 * 0.05, 1e-15);  // the sector, not its bounding box
  // The image through the face phi = opening is the original turned by +30 degrees about z:
  // (x, y, z) -> (c x - s y, s x + c y, z) with c = sqrt(3)/2, s = 1/2, worked out by hand
  // here, every component checked (an identity or a turn the wrong way fails).
  const double r3 = std::sqrt(3.0);
  expect_vec_near(cell.image_position(x, up), {0.05 * std::cos(0.01 + kPi / 6), 0.05 * std::sin(0.01 + kPi / 6), 0.02},
                  1e-15, "image position");
  expect_vec_near(cell.image_velocity(v, up), {r3 / 2 - 1, 0.5 + r3, 3}, 1e-14, "image velocity of (1, 2, 3)");
  expect_vec_near(cell.image_spin(w, up), {-r3 / 2 - 0.25, -0.5 + r3 / 4, 2}, 1e-14, "image spin of (-1, 0.5, 2)");
  // A vector of the image's frame (e.g. a force on the image) turned back by -30 degrees.
  expect_vec_near(cell.original_frame_vector({r3 / 2 - 1, 0.5 + r3, 3}, up), v, 1e-14, "back to the original frame");
  expect_vec_near(cell.original_frame_vector(Vec3{1, 0, 0}, up), {r3 / 2, -0.5, 0}, 1e-15, "e_x back");
  // Only the face the particle is near gives an image.
  int n = 0;
  cell.for_each_image(x, 0.003, [&](Image im) { EXPECT_EQ(im.rot, 1); ++n; });
  EXPECT_EQ(n, 1);
  cell.for_each_image(polar(0.05, kOpening / 2, 0.02), 0.003, [&](Image) { ++n; });
  EXPECT_EQ(n, 1);
  // Too close to the axis, a particle would meet its own image: refused with a clear error.
  EXPECT_THROW(cell.for_each_image(polar(0.004, kOpening / 2, 0.02), 0.003, [](Image) {}), std::invalid_argument);
}

TEST(Wedge, WrapRotatesSpinAndStoredHistories) {
  const PeriodicCell cell = wedge();
  Particles p;
  p.add(0, kRadius, kDensity, polar(0.05, kOpening + 0.02, 0.01), {1, 0, 0}, {0, 1, 0});
  p.history_first = {0, 1};
  ContactHistory h;
  h.tangential_spring = {1e-5, 0, 0};
  h.rolling_spring = {0, 2e-5, 0};
  h.torsion_spring = 3e-6;
  p.history_store = {{7, h}};
  wrap_owned(p, cell);
  EXPECT_NEAR(std::atan2(p.x[0].y, p.x[0].x), 0.02, 1e-13);
  const Vec3 expect_v{std::cos(-kOpening), std::sin(-kOpening), 0};
  EXPECT_NEAR(norm(p.v[0] - expect_v), 0, 1e-14);
  EXPECT_NEAR(norm(p.w[0] - Vec3{-std::sin(-kOpening), std::cos(-kOpening), 0}), 0, 1e-14);
  const ContactHistory& r = p.history_store[0].history;
  EXPECT_NEAR(norm(r.tangential_spring - 1e-5 * expect_v), 0, 1e-19);
  // (0, a, 0) turned by -30 degrees: (a sin 30, a cos 30, 0), every component.
  expect_vec_near(r.rolling_spring, {2e-5 * 0.5, 2e-5 * std::sqrt(3.0) / 2, 0}, 1e-19, "rolling spring");
  EXPECT_EQ(r.torsion_spring, 3e-6);
}

// The same sliding pair, once in the middle of the wedge and once crossing the face phi =
// opening while in contact (a grain is wrapped at a rebuild, the contact then goes through a
// rotated image, and the spring stored with the lower id is rotated with it): in the local
// polar frame both runs agree to round-off, during the contact and after it. Without rotating
// the stored spring on wrapping they differ at the percent level.
// Both the paper's 30 degree wedge and a 90 degree one, whose images lie outside the cell's
// bounding box (x < 0 or y < 0) rather than inside it.
TEST(Wedge, PairAcrossTheFacesFeelsTheSameForcesAsAwayFromThem) {
  const double dt = contact_time() / 50;
  for (const double opening : {kOpening, kPi / 2}) {
    SCOPED_TRACE("wedge of " + std::to_string(opening * 180 / kPi) + " degrees");
    struct State { Vec3 polar_x, v, w, f, t; };
    auto run = [&](double phi0, int steps) {
      Simulation sim(sliding_pair(phi0), wedge(opening), split_bottom_contact(0.3), dt, 2e-4);
      for (int s = 0; s < steps; ++s) sim.step();
      std::vector<State> out(2);
      const Particles& p = sim.particles();
      for (std::size_t i = 0; i < p.n_owned; ++i) {
        const Vec3& x = p.x[i];
        out[p.id[i]] = {{std::hypot(x.x, x.y), std::atan2(x.y, x.x), x.z}, local(p.v[i], x), local(p.w[i], x),
                        local(p.ft[i].f, x), local(p.ft[i].t, x)};
      }
      return out;
    };
    // At 0.5 m/s the pair crosses the face after about 20 steps; the contact lasts about 50.
    for (int steps : {35, 300}) {
      const auto mid = run(opening / 2 - 0.003, steps);
      const auto across = run(opening - 0.003, steps);
      for (int g = 0; g < 2; ++g) {
        EXPECT_LT(across[g].polar_x.y, 0.5 * opening) << "grain " << g << " should have been wrapped";
        EXPECT_NEAR(std::remainder(across[g].polar_x.y - mid[g].polar_x.y - 0.5 * opening, opening), 0, 1e-11);
        EXPECT_NEAR(mid[g].polar_x.x, across[g].polar_x.x, 1e-13);
        EXPECT_NEAR(mid[g].polar_x.z, across[g].polar_x.z, 1e-13);
        auto same = [&](const Vec3& a, const Vec3& b, const char* what) {
          EXPECT_LT(norm(a - b), 1e-9 * norm(a) + 1e-300)
              << what << " of grain " << g << " after " << steps << " steps";
        };
        same(mid[g].v, across[g].v, "velocity");
        same(mid[g].w, across[g].w, "spin");
        if (steps == 35) {
          same(mid[g].f, across[g].f, "force");
          same(mid[g].t, across[g].t, "torque");
        }
      }
      if (steps == 35) {
        // In contact, with a loaded tangential spring (the torque comes from it alone).
        EXPECT_GT(norm(mid[0].f), 1e-4);
        EXPECT_GT(norm(mid[0].t), 1e-3 * norm(mid[0].f) * kRadius);
      }
    }
  }
}

// Two grains side by side in phi, one on each side of the face phi = opening (so that they
// touch only through a rotated image: the halo's ghost with its position, velocity and spin
// turned by the opening), approaching azimuthally with a sliding velocity along z and spins
// that load the tangential spring; against the same pair in the middle of the wedge. In the
// local polar frame both runs agree to round-off. (The pair above crosses the face together,
// so at most briefly through an image: it passed with ghost velocities and spins not turned.)
Particles pair_in_phi(double phi_a, double phi_b) {
  const double r = 0.05;
  auto global = [](const Vec3& l, double phi) {  // local (radial, azimuthal, z) -> global at phi
    return Vec3{std::cos(phi) * l.x - std::sin(phi) * l.y, std::sin(phi) * l.x + std::cos(phi) * l.y, l.z};
  };
  Particles p;
  p.add(0, kRadius, kDensity, polar(r, phi_a, 0.01), global({0.01, 0.03, 0.01}, phi_a), global({0, 0, 3}, phi_a));
  p.add(1, kRadius, kDensity, polar(r, phi_b, 0.01), global({-0.01, -0.03, -0.01}, phi_b), global({1, 0, 0}, phi_b));
  return p;
}

TEST(Wedge, PairTouchingThroughTheFaceFeelsTheSameForcesAsAwayFromIt) {
  const double dt = contact_time() / 50, r = 0.05;
  // Centres 2 R - 1 um apart along the chord: the grains touch from the first step.
  const double gap = 2 * std::asin((2 * kRadius - 1e-6) / (2 * r));
  struct State { Vec3 polar_x, v, w, f, t; };
  auto run = [&](double phi_a, int steps) {
    Simulation sim(pair_in_phi(phi_a, phi_a + gap), wedge(), split_bottom_contact(0.3), dt, 2e-4);
    for (int s = 0; s < steps; ++s) sim.step();
    std::vector<State> out(2);
    const Particles& p = sim.particles();
    for (std::size_t i = 0; i < p.n_owned; ++i) {
      const Vec3& x = p.x[i];
      out[p.id[i]] = {{std::hypot(x.x, x.y), std::atan2(x.y, x.x), x.z}, local(p.v[i], x), local(p.w[i], x),
                      local(p.ft[i].f, x), local(p.ft[i].t, x)};
    }
    return out;
  };
  for (int steps : {20, 300}) {  // in contact (it lasts about 50 steps), and after it
    const auto mid = run(kOpening / 2 - gap / 2, steps);
    const auto across = run(kOpening - gap / 2, steps);  // grain 1 starts at phi = gap/2 after wrapping
    EXPECT_GT(across[0].polar_x.y, 0.5 * kOpening) << "grain 0 stays beside the face";
    EXPECT_LT(across[1].polar_x.y, 0.5 * kOpening) << "grain 1 lies across it";
    for (int g = 0; g < 2; ++g) {
      EXPECT_NEAR(std::remainder(across[g].polar_x.y - mid[g].polar_x.y - 0.5 * kOpening, kOpening), 0, 1e-11);
      EXPECT_NEAR(mid[g].polar_x.x, across[g].polar_x.x, 1e-13);
      EXPECT_NEAR(mid[g].polar_x.z, across[g].polar_x.z, 1e-13);
      auto same = [&](const Vec3& a, const Vec3& b, const char* what) {
        EXPECT_LT(norm(a - b), 1e-9 * norm(a) + 1e-300) << what << " of grain " << g << " after " << steps << " steps";
      };
      same(mid[g].v, across[g].v, "velocity");
      same(mid[g].w, across[g].w, "spin");
      if (steps == 20) {
        same(mid[g].f, across[g].f, "force");
        same(mid[g].t, across[g].t, "torque");
      }
    }
    if (steps == 20) {
      EXPECT_GT(norm(mid[0].f), 1e-4) << "in contact";
      EXPECT_GT(norm(mid[0].t), 1e-3 * norm(mid[0].f) * kRadius) << "with a loaded tangential spring";
    }
  }
}

TEST(Wedge, AngularMomentumAboutTheAxisIsConserved) {
  // An agitated frictional gas-to-cluster in the wedge, no walls, no gravity: torques about z
  // balance pair by pair, also through rotated images; in a 30 and a 90 degree wedge.
  for (const double opening : {kOpening, kPi / 2}) {
    SCOPED_TRACE("wedge of " + std::to_string(opening * 180 / kPi) + " degrees");
    SplitBottomConfig c;
    c.common.particles.mean_diameter = 2 * kRadius;
    c.common.particles.polydispersity = 2;
    c.common.particles.density = kDensity;
    c.inner_radius = 0.03;
    c.outer_radius = 0.06;
    c.split_radius = 0.045;
    c.opening = opening;
    c.wall_particle_diameter = 2 * kRadius;
    Particles p;
    insert_grains(p, c, std::lround(300 * opening / kOpening), 0.0, 0.012, 5);  // same density
    std::mt19937_64 rng(3);
    std::normal_distribution<double> g(0.0, 0.3);
    for (std::size_t i = 0; i < p.n_owned; ++i) {
      p.v[i] = {g(rng), g(rng), g(rng)};
      p.w[i] = {100 * g(rng), 100 * g(rng), 100 * g(rng)};
    }
    Simulation sim(std::move(p), wedge(opening), split_bottom_contact(0.3), contact_time() / 50, 2e-4);
    auto lz = [&] {
      const Particles& q = sim.particles();
      double L = 0;
      for (std::size_t i = 0; i < q.n_owned; ++i)
        L += q.mass[i] * (q.x[i].x * q.v[i].y - q.x[i].y * q.v[i].x) + q.w[i].z / q.inv_inertia[i];
      return L;
    };
    double scale = 0;
    for (std::size_t i = 0; i < sim.particles().n_owned; ++i)
      scale += sim.particles().mass[i] * norm(sim.particles().x[i]) * norm(sim.particles().v[i]);
    const double L0 = lz();
    long image_contacts = 0;
    struct Count : Observer {
      long* n;
      explicit Count(long* c) : n(c) { interval = 1; }
      void observe(const Simulation& s) override {
        *n += s.contact_sums().total_ghost_contacts();
      }
    };
    sim.add_observer(std::make_shared<Count>(&image_contacts));
    sim.run(1500);
    EXPECT_GT(image_contacts, 100) << "contacts through the rotated images must have been exercised";
    EXPECT_NEAR((lz() - L0) / scale, 0, 1e-12);
  }
}

TEST(Walls, RotatingWallParticleMovesOnItsCircle) {
  const double omega = 2 * kPi * 0.75, dt = contact_time() / 50, r = 0.1, z = 0.004, phi0 = 0.4;
  Particles p;
  p.add(0, kRadius, kDensity, polar(r, phi0, z));
  attach_to_wall(p, 0, Motion::rotating);
  Simulation sim(std::move(p), wedge(), split_bottom_contact(), dt, 2e-4);
  sim.set_gravity({0, 0, -9.81});
  sim.add_control(std::make_unique<PrescribedRotation>(omega));
  const long steps = 40000;  // 0.6 s: 0.45 turns, several passes through the wedge's faces
  for (long s = 0; s < steps; ++s) {
    sim.step();
    if (s % 1000 == 0) {
      const Vec3& x = sim.particles().x[0];
      ASSERT_NEAR(std::hypot(x.x, x.y), r, 1e-12 * r);
      ASSERT_EQ(x.z, z);
    }
  }
  const Particles& q = sim.particles();
  const double phi = std::atan2(q.x[0].y, q.x[0].x);
  EXPECT_NEAR(std::remainder(phi - (phi0 + omega * steps * dt), kOpening), 0, 1e-9);
  EXPECT_NEAR(norm(q.v[0] - cross(Vec3{0, 0, omega}, q.x[0])), 0, 1e-12);
  EXPECT_NEAR(norm(q.w[0] - Vec3{0, 0, omega}), 0, 1e-12);
  EXPECT_GT(sim.neighbors().n_rebuilds(), 10u);
}

// Wall particles move as prescribed with zero inverse mass and inertia: measure() leaves them
// out of the grains' energies, kinetic stress and solid volume (before, their rotational energy
// 1 / inv_inertia * w^2 made every measurement NaN).
TEST(Walls, MeasurementCountsOnlyTheGrains) {
  const double dt = contact_time() / 50, u = 0.03, spin = 40, omega = 2 * kPi * 0.5;
  Particles p;
  p.add(0, kRadius, kDensity, polar(0.05, 0.2, 0.01));   // grains, far apart: no contacts
  p.add(1, kRadius, kDensity, polar(0.05, 0.35, 0.02));
  p.add(2, kRadius, kDensity, polar(0.1, 0.3, 0.004));   // a rotating and a fixed wall particle
  p.add(3, kRadius, kDensity, polar(0.08, 0.1, 0.004));
  p.v[0] = {0, 0, u};
  p.v[1] = {0, 0, -u};
  p.w[0] = {0, spin, 0};
  p.w[1] = {spin, 0, 0};
  attach_to_wall(p, 2, Motion::rotating);
  attach_to_wall(p, 3, Motion::fixed);
  Simulation sim(std::move(p), wedge(), split_bottom_contact(), dt, 2e-4);
  const double g = 9.81;
  sim.set_gravity({0, 0, -g});
  sim.add_control(std::make_unique<PrescribedRotation>(omega));
  sim.run(20);
  const Particles& q = sim.particles();
  double m = 0, inertia = 0, potential = 0, u_now[2] = {0, 0}, wall_speed = 0;
  for (std::size_t i = 0; i < q.n_owned; ++i) {
    if (q.id[i] == 2) wall_speed = norm(q.v[i]);
    if (q.id[i] >= 2) continue;
    m = q.mass[i];
    inertia = 1 / q.inv_inertia[i];
    potential += q.mass[i] * g * q.x[i].z;
    u_now[q.id[i]] = q.v[i].z;
  }
  ASSERT_NEAR(wall_speed, omega * 0.1, 1e-9);  // the rotating wall particle moves
  const Measurement r = sim.measure();
  // Gravity kicks both grains alike, so their velocities about the mean stay +-u.
  EXPECT_NEAR(u_now[0] - u_now[1], 2 * u, 1e-12);
  EXPECT_NEAR(r.kinetic_energy, m * u * u, 1e-9 * m * u * u);
  EXPECT_NEAR(r.rotational_energy, inertia * spin * spin, 1e-9 * inertia * spin * spin);
  EXPECT_NEAR(r.potential_energy, potential, 1e-9 * potential);
  const double grain_volume = 4.0 / 3.0 * kPi * kRadius * kRadius * kRadius;
  EXPECT_NEAR(r.volume_fraction, 2 * grain_volume / wedge().volume(), 1e-12);
  EXPECT_NEAR(r.kinetic_stress.m[2][2], 2 * m * u * u / wedge().volume(), 1e-9 * m * u * u / wedge().volume());
  EXPECT_EQ(r.rattler_fraction, 1.0);  // two free grains without contacts; the walls are not counted
}

namespace {

// A grain dropped on a floor comes to rest; returns its overlap with the floor.
double rest_overlap_on(bool rough) {
  const double dt = contact_time() / 50, g = 9.81;
  Particles p;
  PeriodicCell box({0.02, 0.02, 0.02}, {false, false, false});
  if (rough) {
    p.add(0, kRadius, kDensity, {0.01, 0.01, 0.0});  // the floor: one fixed wall particle
    attach_to_wall(p, 0, Motion::fixed);
  }
  p.add(1, kRadius, kDensity, {0.01, 0.01, (rough ? 2 : 1) * kRadius + 2e-4});
  Simulation sim(std::move(p), box, split_bottom_contact(), dt, 2e-4);
  sim.set_gravity({0, 0, -g});
  if (!rough)
    sim.add_force_contribution(std::make_shared<SmoothWalls>(split_bottom_contact(), std::vector<CylinderWall>{},
                                                             std::vector<SplitFloor>{{0.0, 1.0, 0.0, 0.0}}));
  sim.run(std::lround(0.15 / dt));  // 0.15 s: about 70 damping times of the contact
  const Particles& q = sim.particles();
  for (std::size_t i = 0; i < q.n_owned; ++i)
    if (q.id[i] == 1) {
      EXPECT_LT(norm(q.v[i]), 1e-9);
      return (rough ? 2 : 1) * kRadius - q.x[i].z;
    }
  return NAN;
}

}  // namespace

TEST(Walls, GrainRestsOnFixedRoughFloorAtStaticOverlap) {
  const double expect = sphere_mass(kRadius, kDensity) * 9.81 / kK;
  EXPECT_NEAR(rest_overlap_on(true) / expect, 1.0, 1e-6);
}

TEST(Walls, GrainRestsOnSmoothFloorAtStaticOverlap) {
  const double expect = sphere_mass(kRadius, kDensity) * 9.81 / kK;
  EXPECT_NEAR(rest_overlap_on(false) / expect, 1.0, 1e-6);
}

// A grain on the rotating part of the smooth floor is dragged along by friction until it rolls
// without slipping (a ball on a turntable: its surface at the contact moves with the floor),
// held by the loaded tangential spring of its wall contact; it passes through the periodic faces. The wall contact's history
// must survive every pair-list rebuild and be rotated when the grain is wrapped: then the
// trajectory does not depend on when rebuilds happen (skin), to round-off.
TEST(Walls, SmoothWallHistoryFollowsTheGrainThroughRebuildsAndFaces) {
  const double dt = contact_time() / 50, omega = 3.0, r = 0.1;
  auto run = [&](double skin) {
    Particles p;
    p.add(0, kRadius, kDensity, polar(r, 0.45, kRadius - sphere_mass(kRadius, kDensity) * 9.81 / kK));
    Simulation sim(std::move(p), wedge(), split_bottom_contact(0.5), dt, skin);
    sim.set_gravity({0, 0, -9.81});
    sim.add_force_contribution(std::make_shared<SmoothWalls>(split_bottom_contact(0.5), std::vector<CylinderWall>{},
                                                             std::vector<SplitFloor>{{0.0, 0.085, 0.0, omega}}));
    sim.run(std::lround(0.4 / dt));  // 1.2 rad: through the faces twice
    return std::make_tuple(sim.particles().x[0], sim.particles().v[0], sim.particles().w[0],
                           sim.neighbors().n_rebuilds());
  };
  const auto [x1, v1, w1, n1] = run(2e-4);
  const auto [x2, v2, w2, n2] = run(7e-5);
  EXPECT_GT(n2, n1 + 10);
  EXPECT_LT(norm(x1 - x2), 1e-12);
  EXPECT_LT(norm(v1 - v2), 1e-9 * norm(v1));
  // Rolling without slipping: at the contact point (bottom of the grain) the grain's surface
  // moves with the floor, while its centre lags behind the floor (2/7 of its speed at first).
  const Vec3 bottom = x1 - Vec3{0, 0, x1.z};
  const Vec3 floor_velocity = cross(Vec3{0, 0, omega}, bottom);
  EXPECT_LT(norm(v1 + cross(w1, Vec3{0, 0, -x1.z}) - floor_velocity), 1e-3 * omega * r);
  EXPECT_GT(norm(v1 - floor_velocity), 0.3 * omega * r);
}

TEST(ErfFit, RecoversCentreAndWidthWithHonestErrors) {
  std::mt19937_64 rng(11);
  std::normal_distribution<double> noise(0.0, 0.01);
  std::vector<double> r, y, s;
  for (int k = 0; k < 40; ++k) {
    const double x = 0.02 + k * 0.0025;
    r.push_back(x);
    y.push_back(0.5 + 0.5 * std::erf((x - 0.07) / 0.012) + noise(rng));
    s.push_back(0.01);
  }
  const ErfFitResult f = fit_erf_profile(r, y, s, 0.06, 0.02);
  ASSERT_TRUE(f.converged);
  EXPECT_NEAR(f.centre, 0.07, 4 * f.centre_err);
  EXPECT_NEAR(f.width, 0.012, 4 * f.width_err);
  EXPECT_LT(f.centre_err, 1e-3);
  EXPECT_GT(f.centre_err, 1e-5);
}

// The scene's (r, z) fields come from the CG module: a rigid rotation v = Omega x r of a lattice
// of small grains in the wedge gives omega = v_phi / r = Omega at every node and no strain rate.
// The CG velocity is a kernel-weighted mean over a few hundred grains, whose mean radius is off
// the node's by about w / sqrt(N): omega/Omega scatters by ~0.5% (1% at the innermost node), and
// the strain rate r d(omega)/dr, a difference of neighbouring nodes times r/dr, by a few % of
// Omega (one-sided at the end nodes: up to 0.2 Omega). A missing 1/r, the wrong basis, or a
// strain rate without the -V_phi/r term (which gives Omega) are far outside.
TEST(SplitBottomFields, RigidRotationHasUniformOmegaAndNoStrainRate) {
  const double a = 1.2e-3, radius = 0.5e-3, omega = 3.0;
  Particles p;
  std::uint32_t id = 0;
  for (double x = 0; x < 0.081; x += a)
    for (double y = 0; y < 0.081; y += a)
      for (double z = 0.5 * a; z < 0.02; z += a) {
        const double r = std::hypot(x, y), phi = std::atan2(y, x);
        if (r < 0.03 || r > 0.08 || phi >= kOpening - 1e-9) continue;
        p.add(id++, radius, kDensity, {x, y, z}, {-omega * y, omega * x, 0});
      }
  Simulation sim(std::move(p), wedge(kOpening, 0.09), split_bottom_contact(), contact_time() / 50, 1e-4);
  const RZGrid grid{8, 2, 0.035, 0.075, 0.005, 0.015};
  auto fields = std::make_shared<CGRZFields>(grid, kOpening, 2e-3, 2 * radius, kDensity, kK);
  sim.add_observer(std::make_shared<FieldSampler>(fields, 1, 0.0));
  sim.run(1);
  const RZFields f = fields->fields(sim);
  ASSERT_GT(f.samples, 0);
  for (int k = 0; k < grid.nz; ++k)
    for (int i = 0; i < grid.nr; ++i) {
      const int c = grid.index(i, k);
      EXPECT_GT(f.count[c], 100);
      const bool end = i == 0 || i == grid.nr - 1;
      EXPECT_NEAR(f.omega[c] / omega, 1.0, 2e-2) << "node r = " << grid.r_centre(i) << ", z = " << grid.z_centre(k);
      EXPECT_LT(f.strain_rate[c] / omega, end ? 0.3 : 0.1) << "node r = " << grid.r_centre(i) << ", z = " << grid.z_centre(k);
    }
}

namespace {

SplitBottomConfig read_split_bottom(const std::vector<std::string>& extra) {
  Config cfg = Config::from_string(R"(
[scene]
type = "split_bottom"
[particles]
mean_diameter = 2.2e-3
density = 2000
[contact]
stiffness = 100
restitution = 0.469
)", extra);
  return read_split_bottom_config(cfg);
}

std::string error_of(const std::vector<std::string>& extra) {
  try {
    read_split_bottom(extra);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(SplitBottomConfig, NumberOfGrainsFollowsFromTheHeightAndBack) {
  const SplitBottomConfig c = read_split_bottom({"geometry.fill_height=0.04"});
  // 0.6 of the 30 degree annular sector (R_i = 14.7 mm, R_o = 110 mm) 40 mm high, over the mean
  // volume of diameters uniform in [d_min, 2 d_min] with mean 2.2 mm.
  const double d1 = 2 * 2.2e-3 / 3, mean_d3 = 15 * d1 * d1 * d1 / 4;
  const double n = 0.6 * (kPi / 12) * (0.110 * 0.110 - 0.0147 * 0.0147) * 0.04 / (kPi / 6 * mean_d3);
  EXPECT_NEAR(static_cast<double>(c.count), n, 0.5);
  const SplitBottomConfig back = read_split_bottom({"particles.count=" + std::to_string(c.count)});
  EXPECT_NEAR(back.fill_height, 0.04, 0.04 / n);
}

TEST(SplitBottomConfig, BadInputsNameTheKeyAndWhatIsAllowed) {
  EXPECT_NE(error_of({"geometry.wedge_angle_degrees=120"}).find("geometry.wedge_angle_degrees"), std::string::npos);
  EXPECT_NE(error_of({"geometry.split_radius=0.2"}).find("inner_radius < split_radius < outer_radius"), std::string::npos);
  EXPECT_NE(error_of({"particles.count=100", "geometry.fill_height=0.04"}).find("contradict"), std::string::npos);
  EXPECT_NE(error_of({"run.time=1", "measure.start_time=2"}).find("measure.start_time"), std::string::npos);
  EXPECT_NE(error_of({"geometry.fill_heigth=0.04"}).find("fill_heigth"), std::string::npos);
  // d = 3.3 mm at R_i = 14.7 mm: grains near the inner wall would touch their own images.
  EXPECT_NE(error_of({"particles.mean_diameter=3.3e-3"}).find("geometry.inner_radius"), std::string::npos);
  EXPECT_EQ(error_of({"particles.mean_diameter=3.3e-3", "geometry.inner_radius=0.02"}), "");
  EXPECT_NE(error_of({"geometry.wedge_angle_degrees=90", "geometry.wall_tile_degrees=40"}).find("geometry.wall_tile_degrees"),
            std::string::npos);  // 90 / 40 is no whole number of tiles
  EXPECT_NE(error_of({"geometry.wall_tile_degrees=45"}).find("geometry.wall_tile_degrees"), std::string::npos);  // > 30
}

// Each ring of one tile holds floor(tile r / d_w) wall particles, so a 90 degree wedge in one
// tile has denser rings than three 30 degree ones (floor(3 x) >= 3 floor(x)). With 30 degree
// tiles, the default for a multiple of 30 degrees, the 90 degree wall layer is the 30 degree
// one repeated three times: the same particles per area, and the same positions in the first tile.
TEST(SplitBottomConfig, WallTilesGiveWedgesTheSameWallLayerPerArea) {
  const double top = 0.045;
  const Particles w30 = wall_particles(read_split_bottom({}), top);
  const Particles w90 = wall_particles(
      read_split_bottom({"geometry.wedge_angle_degrees=90", "geometry.wall_tile_degrees=90"}), top);
  const Particles tiled = wall_particles(read_split_bottom({"geometry.wedge_angle_degrees=90"}), top);
  EXPECT_GT(w90.size(), 3 * w30.size());
  ASSERT_EQ(tiled.size(), 3 * w30.size());
  std::size_t in_first_tile = 0;
  for (std::size_t i = 0; i < tiled.size(); ++i) {
    if (std::atan2(tiled.x[i].y, tiled.x[i].x) >= kOpening - 1e-12) continue;
    bool found = false;
    for (std::size_t j = 0; j < w30.size() && !found; ++j)
      found = norm(tiled.x[i] - w30.x[j]) < 1e-12 && tiled.species[i] == w30.species[j];
    EXPECT_TRUE(found) << "wall particle " << i << " of the tiled 90 degree layer is not in the 30 degree one";
    ++in_first_tile;
  }
  EXPECT_EQ(in_first_tile, w30.size());
}
