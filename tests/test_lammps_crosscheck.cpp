// Comparison with an independent code: the shared SS4096 state evaluated by LAMMPS
// (compute pressure NULL virial at step 0, tangential springs zero) gives a contact-virial
// pressure of 1050.41381702 with 13398 contacts (bench/data/README.md). The trace does not
// see tangential forces, so this checks the normal law, the mass-scaled damping and the
// Lees-Edwards velocity jump of images across the sheared faces.
#include <gtest/gtest.h>

#include <filesystem>

#include "cases/packing.hpp"
#include "core/config.hpp"
#include "cases/scene_config.hpp"
#include "engine/simulation.hpp"
#include "tests/ss4096_scene.hpp"

using namespace rheodem;

TEST(LammpsCrossCheck, StepZeroVirialPressureAndContacts) {
  // The project carries the state (bench/data): missing, it is a broken checkout, not a skip.
  const std::string path = std::string(RHEODEM_BENCH_DATA) + "/ss4096_start.txt";
  ASSERT_TRUE(std::filesystem::exists(path)) << path << " not found";
  Packing pk = read_start_file(path, 1.0);
  ASSERT_EQ(pk.particles.n_owned, 4096u);
  PeriodicCell cell(pk.box, {true, true, true});
  cell.enable_lees_edwards(0.316, 0.0);
  const SceneConfig s = test::ss4096_scene();
  EXPECT_EQ(s.contact.damping, DampingMode::mass_scaled);
  EXPECT_EQ(s.contact.normal.gamma, 85.628514);
  EXPECT_DOUBLE_EQ(s.contact.tangential.k, 28600);  // 0.286 k_n
  EXPECT_EQ(s.skin, 0.2) << "bench/ss4096.toml's skin (skin_over_diameter 0.2, d = 1)";
  Simulation sim(std::move(pk.particles), cell, s.contact, s.dt, s.skin);
  sim.set_streaming_profile(0.316);
  sim.initialise();
  const Measurement m = sim.measure();
  const double p_vir = m.contact_stress.trace() / 3.0;
  std::printf("step-0 contact-virial pressure %.11f (LAMMPS 1050.41381702), contacts %ld (LAMMPS 13398)\n",
              p_vir, m.contacts);
  EXPECT_EQ(m.contacts, 13398);
  EXPECT_NEAR(p_vir / 1050.41381702 - 1.0, 0.0, 1e-9);
}
