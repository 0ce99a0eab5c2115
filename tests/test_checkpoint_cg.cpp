// Checkpoint/restart of the live coarse graining: a simple-shear run with [cg.*] tables stopped
// at a checkpoint inside the CG averaging (a windowed y profile with windows written before the
// stop, and one whole-run box average) and restarted writes the same /cg output, bit for bit
// (means, standard errors, sample counts, step ranges), as the uninterrupted run. Run on 1 rank
// and under mpirun on 2 ranks (ctest test_checkpoint_cg and test_checkpoint_cg_2ranks).
#include <gtest/gtest.h>
#include <hdf5.h>
#include <mpi.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <string>
#include <map>
#include <sstream>

#include "analysis/output/checkpoint.hpp"
#include "analysis/output/run_file.hpp"
#include "cases/simple_shear/simple_shear.hpp"
#include "core/config.hpp"
#include "tests/checkpoint_test_support.hpp"

using namespace rheodem;
namespace fs = std::filesystem;

namespace {

using test::world_rank;
using test::world_size;
using test::same_bits;

// The scene of test_checkpoint.cpp with two live CG definitions. Strain per step ~1.6e-4 here:
// the profile evaluates every ~30 steps from strain 0.01 on and writes a window every 3
// evaluations; the box average covers the whole run.
const std::string kScene = test::small_shear_scene() + R"(
[steady]
min_strain = 0.0
window_strain = 0.004
[cg.profile]
coordinates = "y"
width = 1.0
ny = 6
interval_strain = 0.005
start_strain = 0.01
window = 3
[cg.box]
coordinates = "0d"
interval_strain = 0.004
)" + test::kSmallShearOutput;

std::string dir() {
  static const std::string d = test::scratch_directory("rheodem_test_checkpoint_cg");
  return d;
}

Domain world_domain() { return world_size() > 1 ? Domain(MPI_COMM_WORLD, {0, 0, 0}) : Domain{}; }

// A guarded run to `strain` writing `output`, from `restart` if given; a last checkpoint at the end.
SimpleShearResult run(const std::string& output, double strain, const std::string& restart = "") {
  std::ostringstream toml;
  toml << kScene << "file = \"" << output << "\"\n[run]\nstrain = " << strain
       << "\n[checkpoint]\ninterval_steps = 1000000000\n";
  Config cfg = Config::from_string(toml.str(), {}, "test.toml");
  const SceneConfig scene = read_scene_config(cfg);
  ShearRunOptions o;
  o.comm = MPI_COMM_WORLD;
  o.config_toml = cfg.resolved_toml();
  if (!restart.empty()) {
    o.restart_file = restart;
    o.restart = std::make_shared<CheckpointData>(read_checkpoint(restart, MPI_COMM_WORLD));
  }
  auto file = std::make_shared<RunFile>(output, MPI_COMM_WORLD, o.config_toml, std::map<std::string, std::string>{});
  return run_simple_shear(scene, file, world_domain(), o);
}

// Every dataset under /cg (by path, as doubles) and the numeric attributes of its groups,
// except the wall-clock ones.
struct CgOutput {
  std::map<std::string, std::vector<double>> data;
  std::map<std::string, double> attributes;
};

herr_t visit(hid_t root, const char* name, const H5O_info_t* info, void* out_ptr) {
  auto& out = *static_cast<CgOutput*>(out_ptr);
  const std::string path = name;
  if (info->type == H5O_TYPE_DATASET) {
    const hid_t d = H5Dopen2(root, name, H5P_DEFAULT);
    const hid_t s = H5Dget_space(d);
    std::vector<double> v(H5Sget_simple_extent_npoints(s));
    H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
    H5Sclose(s);
    H5Dclose(d);
    out.data[path] = std::move(v);
  } else if (info->type == H5O_TYPE_GROUP) {
    const hid_t g = H5Oopen(root, name, H5P_DEFAULT);
    for (hsize_t k = 0; k < info->num_attrs; ++k) {
      char an[256];
      H5Aget_name_by_idx(g, ".", H5_INDEX_NAME, H5_ITER_INC, k, an, sizeof an, H5P_DEFAULT);
      const std::string attr = an;
      const hid_t a = H5Aopen(g, an, H5P_DEFAULT);
      const hid_t t = H5Aget_type(a);
      if (H5Tget_class(t) == H5T_FLOAT && attr != "seconds" && attr != "fraction_of_shear_phase") {
        double v = 0;
        H5Aread(a, H5T_NATIVE_DOUBLE, &v);
        out.attributes[path + "@" + attr] = v;
      }
      H5Tclose(t);
      H5Aclose(a);
    }
    H5Oclose(g);
  }
  return 0;
}

CgOutput read_cg(const std::string& path) {
  CgOutput out;
  const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  EXPECT_GE(f, 0) << path;
  const hid_t g = H5Gopen2(f, "/cg", H5P_DEFAULT);
  H5Ovisit2(g, H5_INDEX_NAME, H5_ITER_INC, visit, &out, H5O_INFO_BASIC | H5O_INFO_NUM_ATTRS);
  H5Gclose(g);
  H5Fclose(f);
  return out;
}

// `b` holds every dataset of `a`, bit for bit, and the same group attributes.
void expect_same_cg(const CgOutput& a, const CgOutput& b, const std::string& which) {
  EXPECT_EQ(a.data.size(), b.data.size()) << which;
  for (const auto& [path, v] : a.data) {
    const auto it = b.data.find(path);
    if (it == b.data.end()) {
      ADD_FAILURE() << path << " missing " << which;
      continue;
    }
    EXPECT_TRUE(same_bits(v, it->second)) << path << " " << which;
  }
  EXPECT_EQ(a.attributes, b.attributes) << "samples, step ranges, evaluations " << which;
}

herr_t collect_window_meta(hid_t, const char* name, const H5L_info_t*, void* names_ptr) {
  const std::string n = name;
  if (n.find(".window.") != std::string::npos && n.size() > 5 && n.compare(n.size() - 5, 5, ".meta") == 0)
    static_cast<std::vector<std::string>*>(names_ptr)->push_back(n);
  return 0;
}

// A copy of checkpoint `from` whose coarse-graining windows are recorded as format version 1
// recorded them: one more cell value (a length drift that nothing read) before the
// wedge opening. The inserted value is not 0, so reading it as the wedge opening would show.
void write_with_old_window_layout(const std::string& from, const std::string& to) {
  constexpr std::size_t kWedgeOpeningAt = 9 + 10;  // state values, then the cell's 11th
  fs::copy_file(from, to, fs::copy_options::overwrite_existing);
  const hid_t f = H5Fopen(to.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  ASSERT_GE(f, 0) << to;
  const hid_t g = H5Gopen2(f, "/state", H5P_DEFAULT);
  std::vector<std::string> names;
  H5Literate(g, H5_INDEX_NAME, H5_ITER_INC, nullptr, collect_window_meta, &names);
  ASSERT_EQ(names.size(), 2u) << "the profile's two written windows (the box average has none yet)";
  for (const std::string& name : names) {
    const hid_t d = H5Dopen2(g, name.c_str(), H5P_DEFAULT);
    const hid_t space = H5Dget_space(d);
    std::vector<double> v(H5Sget_simple_extent_npoints(space));
    H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
    H5Sclose(space);
    H5Dclose(d);
    ASSERT_EQ(v.size(), kWedgeOpeningAt + 1) << name;
    v.insert(v.begin() + kWedgeOpeningAt, 0.25);
    H5Ldelete(g, name.c_str(), H5P_DEFAULT);
    const hsize_t n = v.size();
    const hid_t s = H5Screate_simple(1, &n, nullptr);
    const hid_t out = H5Dcreate2(g, name.c_str(), H5T_NATIVE_DOUBLE, s, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    H5Dwrite(out, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
    H5Dclose(out);
    H5Sclose(s);
  }
  H5Gclose(g);
  const int version_1 = 1;  // the format version of that layout
  const hid_t version = H5Aopen(f, "format_version", H5P_DEFAULT);
  H5Awrite(version, H5T_NATIVE_INT, &version_1);
  H5Aclose(version);
  H5Fclose(f);
}

}  // namespace

TEST(CheckpointCg, RestartInsideTheAveragingWritesTheSameCgOutputBitwise) {
  // Shared start: compression and a little shear, before the profile's first evaluation.
  const SimpleShearResult start = run(dir() + "/start.h5", 0.005);
  ASSERT_FALSE(start.checkpoint.empty());
  const SimpleShearResult whole = run(dir() + "/whole.h5", 0.08, start.checkpoint);
  // Stopped at strain 0.047: two profile windows written, the third one half full; then continued.
  const SimpleShearResult first = run(dir() + "/parts.h5", 0.047, start.checkpoint);
  const CheckpointData mid = read_checkpoint(first.checkpoint, MPI_COMM_WORLD);
  EXPECT_EQ(mid.extras.number("cg.profile.windows"), 2.0) << "windows written before the stop";
  EXPECT_GT(mid.extras.array("cg.profile.current.meta")[0], 0.0) << "the stop must fall inside a window";
  EXPECT_GT(mid.extras.array("cg.box.current.meta")[0], 5.0) << "and inside the box average";
  // The same checkpoint with its windows in the old layout, read back by a third run below.
  const std::string old_layout = dir() + "/old_layout.ckpt.h5";
  if (world_rank() == 0) write_with_old_window_layout(first.checkpoint, old_layout);
  MPI_Barrier(MPI_COMM_WORLD);
  const SimpleShearResult rest = run(dir() + "/parts.h5", 0.08, first.checkpoint);
  ASSERT_FALSE(rest.interrupted);
  EXPECT_EQ(rest.resumed_from_step, mid.step);
  const SimpleShearResult from_old = run(dir() + "/from_old_layout.h5", 0.08, old_layout);
  EXPECT_EQ(from_old.resumed_from_step, mid.step);
  MPI_Barrier(MPI_COMM_WORLD);  // files closed on every rank
  if (world_rank() != 0) return;

  const CgOutput a = read_cg(dir() + "/whole.h5");
  ASSERT_GE(a.data.size(), 40u);
  expect_same_cg(a, read_cg(dir() + "/parts.h5"), "after the restart");
  expect_same_cg(a, read_cg(dir() + "/from_old_layout.h5"), "after the restart from the old window layout");
  EXPECT_TRUE(a.data.count("profile/0004/velocity")) << "5 profile windows (0000..0003 complete, 0004 the rest)";
  EXPECT_TRUE(a.data.count("box/0000/stress_err"));
  ASSERT_TRUE(a.attributes.count("profile/0002@samples"));
  EXPECT_EQ(a.attributes.at("profile/0002@samples"), 3.0);
}
