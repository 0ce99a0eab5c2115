// Dynamics against an independent code: SS4096 (bench/ss4096.toml, the exact LAMMPS
// parameters) sheared at constant volume in a Lees-Edwards box, with tangential springs that
// carry history, for 6000 steps from bench/data/ss4096_start.txt. The mean p, tau, mu and Z over
// steps 1000..6000 (every 20th) must agree with LAMMPS's means over the same steps
// (tests/data/lammps_ss4096_dynamics.txt, made by bench/lammps_reference) within the
// fluctuations of the two codes' own time series: 4 combined block-averaged standard errors.
// So must the rotational kinetic energy, which the start state has none of: the spins are spun
// up (by step ~700, hence the window) by the tangential forces alone, so it is what sees the
// tangential law and its history (at mu = 0.01 the stresses barely do: with the springs reset
// every step they stayed within 1.3 errors, E_rot fell 13 %, 5.3 errors).
// The trajectories themselves separate (LAMMPS applies the tilt one step late and treats a new
// contact's first tangential force differently; bench/data/README.md), so only means compare.
#include <gtest/gtest.h>
#include <hdf5.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <span>
#include <sstream>
#include <string>
#include <unistd.h>
#include <vector>

#include "analysis/output/run_file.hpp"
#include "analysis/series/statistics.hpp"
#include "cases/simple_shear/simple_shear.hpp"
#include "core/config.hpp"
#include "cases/scene_config.hpp"

using namespace rheodem;

namespace {

constexpr long kSteps = 6000, kEvery = 20;
constexpr long kFirstStep = 1000;  // the means from here: the spins are spun up by step ~700
const std::vector<std::string> kQuantities = {"p", "tau", "mu", "Z", "E_rot"};
constexpr int kCount = 5;

// One code's time series: step, then p, tau, mu, Z, E_rot per row.
struct Series {
  std::vector<long> step;
  std::vector<std::vector<double>> q{kCount};
};

Series read_lammps(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read " + path);
  Series s;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream row(line);
    long step;
    double v[kCount];
    if (!(row >> step >> v[0] >> v[1] >> v[2] >> v[3] >> v[4])) throw std::runtime_error(path + ": bad row '" + line + "'");
    s.step.push_back(step);
    for (int k = 0; k < kCount; ++k) s.q[k].push_back(v[k]);
  }
  return s;
}

std::vector<double> read_column(hid_t file, const std::string& name) {
  const hid_t ds = H5Dopen2(file, ("/time_series/" + name).c_str(), H5P_DEFAULT);
  if (ds < 0) throw std::runtime_error("no /time_series/" + name);
  const hid_t space = H5Dget_space(ds);
  std::vector<double> v(static_cast<std::size_t>(H5Sget_simple_extent_npoints(space)));
  H5Dread(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
  H5Sclose(space);
  H5Dclose(ds);
  return v;
}

// rheodem on SS4096 with bench/ss4096.toml for kSteps steps, sampled every kEvery steps.
Series run_rheodem(const std::string& output) {
  const std::string src = RHEODEM_SOURCE_DIR;
  const double strain_per_sample = kEvery * 1.0190811e-4 * 0.316;
  Config cfg = Config::from_file(src + "/bench/ss4096.toml",
                                 {"particles.start_file=\"" + src + "/bench/data/ss4096_start.txt\"",
                                  "run.steps=" + std::to_string(kSteps), "steady.window_strain=" + format_number(kSteps * 1.0190811e-4 * 0.316),
                                  "output.time_series_strain=" +
                                  format_number(strain_per_sample), "output.file=\"" + output + "\""});
  const SceneConfig scene = read_scene_config(cfg);
  EXPECT_EQ(scene.shear_mode, "constant_volume");
  EXPECT_GT(scene.contact.tangential.k, 0) << "tangential springs with history";
  EXPECT_EQ(scene.time_series_interval, kEvery);
  {
    auto file = std::make_shared<RunFile>(output, MPI_COMM_SELF, cfg.resolved_toml(), std::map<std::string, std::string>{});
    run_simple_shear(scene, file);
  }
  const hid_t f = H5Fopen(output.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (f < 0) throw std::runtime_error("cannot open " + output);
  const std::vector<double> step = read_column(f, "step");
  const std::vector<std::vector<double>> cols = {read_column(f, "pressure"), read_column(f, "tau"),
                                                 read_column(f, "mu"), read_column(f, "coordination"),
                                                 read_column(f, "rotational_energy")};
  H5Fclose(f);
  Series s;
  for (std::size_t i = 0; i < step.size(); ++i) {
    if (step[i] <= 0) continue;  // the start state: LAMMPS's rows begin at step 20
    s.step.push_back(std::lround(step[i]));
    for (int k = 0; k < kCount; ++k) s.q[k].push_back(cols[k][i]);
  }
  return s;
}

}  // namespace

TEST(LammpsDynamics, ConstantVolumeShearMeansAgreeWithLammpsWithinFluctuations) {
  const Series lammps = read_lammps(std::string(RHEODEM_SOURCE_DIR) + "/tests/data/lammps_ss4096_dynamics.txt");
  const std::string output = std::filesystem::temp_directory_path() /
                             ("rheodem_test_lammps_dynamics_" + std::to_string(getpid()) + ".h5");
  const Series ours = run_rheodem(output);
  std::filesystem::remove(output);
  ASSERT_EQ(lammps.step.size(), static_cast<std::size_t>(kSteps / kEvery));
  ASSERT_EQ(ours.step, lammps.step) << "the two series must sample the same steps";
  const std::size_t from = static_cast<std::size_t>(kFirstStep / kEvery - 1);  // row of step kFirstStep
  ASSERT_EQ(lammps.step[from], kFirstStep);
  for (int k = 0; k < kCount; ++k) {
    const MeanError a = block_average(std::span(ours.q[k]).subspan(from)),
                    b = block_average(std::span(lammps.q[k]).subspan(from));
    ASSERT_TRUE(std::isfinite(a.mean) && std::isfinite(a.error)) << kQuantities[k];
    const double combined = std::hypot(a.error, b.error);
    std::printf("%-5s rheodem %.6g +- %.3g, LAMMPS %.6g +- %.3g: difference %.2f combined errors\n",
                kQuantities[k].c_str(), a.mean, a.error, b.mean, b.error, (a.mean - b.mean) / combined);
    EXPECT_GT(a.error, 0) << kQuantities[k] << ": a flow that fluctuates";
    EXPECT_LT(std::abs(a.mean - b.mean), 4 * combined) << kQuantities[k];
  }
}
