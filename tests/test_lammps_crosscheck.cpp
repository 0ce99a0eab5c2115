// Comparison with an independent code: the shared SS4096 state evaluated by LAMMPS
// (compute pressure NULL virial at step 0, tangential springs zero) gives a contact-virial
// pressure of 1050.41381702 with 13398 contacts (bench/data/README.md). The trace does not
// see tangential forces, so this checks the normal law, the mass-scaled damping and the
// Lees-Edwards velocity jump of images across the sheared faces.
#include <gtest/gtest.h>

#include <filesystem>

#include "cases/packing.hpp"
#include "engine/simulation.hpp"

using namespace rheodem;

#ifndef RHEODEM_SHARED_BENCH
#define RHEODEM_SHARED_BENCH "bench/data"
#endif

namespace {

ContactParams ss4096_contact() {
  ContactParams cp;
  cp.damping = DampingMode::mass_scaled;
  cp.normal.k1 = cp.normal.k2max = 1e5;
  cp.normal.gamma = 85.628514;
  cp.tangential = {28600, 24.489755, 0.01, 0.01};
  return cp;
}

}  // namespace

TEST(LammpsCrossCheck, StepZeroVirialPressureAndContacts) {
  const std::string path = std::string(RHEODEM_SHARED_BENCH) + "/ss4096_start.txt";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << path << " not found";
  Packing pk = read_start_file(path, 1.0);
  ASSERT_EQ(pk.particles.n_owned, 4096u);
  PeriodicCell cell(pk.box, {true, true, true});
  cell.enable_lees_edwards(0.316, 0.0);
  Simulation sim(std::move(pk.particles), cell, ss4096_contact(), 1.0190811e-4, 0.2);
  sim.set_streaming_profile(0.316);
  sim.initialise();
  const Measurement m = sim.measure();
  const double p_vir = m.contact_stress.trace() / 3.0;
  std::printf("step-0 contact-virial pressure %.11f (LAMMPS 1050.41381702), contacts %ld (LAMMPS 13398)\n",
              p_vir, m.contacts);
  EXPECT_EQ(m.contacts, 13398);
  EXPECT_NEAR(p_vir / 1050.41381702 - 1.0, 0.0, 1e-9);
}
