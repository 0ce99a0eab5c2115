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

using namespace rheodem;

namespace {

// The SS4096 parameters as bench/ss4096.toml gives them to the benchmark and to
// test_lammps_dynamics (k_n = 1e5, gamma_n = 85.628514 mass-scaled, k_t = 28600,
// gamma_t = 24.489755, mu = 0.01, dt = 1.0190811e-4, skin 0.2).
SceneConfig ss4096_scene() {
  Config cfg = Config::from_file(std::string(RHEODEM_SOURCE_DIR) + "/bench/ss4096.toml");
  return read_scene_config(cfg);
}

}  // namespace

TEST(LammpsCrossCheck, StepZeroVirialPressureAndContacts) {
  // The project carries the state (bench/data): missing, it is a broken checkout, not a skip.
  const std::string path = std::string(RHEODEM_BENCH_DATA) + "/ss4096_start.txt";
  ASSERT_TRUE(std::filesystem::exists(path)) << path << " not found";
  Packing pk = read_start_file(path, 1.0);
  ASSERT_EQ(pk.particles.n_owned, 4096u);
  PeriodicCell cell(pk.box, {true, true, true});
  cell.enable_lees_edwards(0.316, 0.0);
  const SceneConfig s = ss4096_scene();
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
