#pragma once
// Shared by the checkpoint test programs (test_checkpoint, test_checkpoint_cg,
// test_split_bottom_checkpoint): the MPI world, a scratch directory per run, and the bitwise
// comparison of the engine state two checkpoints hold.
#include <gtest/gtest.h>
#include <mpi.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "analysis/output/checkpoint.hpp"

namespace rheodem::test {

// The small stress-controlled simple-shear scene of test_checkpoint and test_checkpoint_cg
// (tests/small_shear_scene.toml, which the shell-driven checkpoint tests run too), without its
// run tables, and the [output] keys both use; each test puts its own tables in between and
// appends the output file name.
inline std::string small_shear_scene() {
  const std::string path = std::string(RHEODEM_TEST_DIR) + "/small_shear_scene.toml";
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read " + path);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}
inline constexpr const char* kSmallShearOutput = R"([output]
quiet = true
time_series_strain = 0.002
snapshot_strain = 0.0
)";

inline int world_rank() { int r; MPI_Comm_rank(MPI_COMM_WORLD, &r); return r; }
inline int world_size() { int r; MPI_Comm_size(MPI_COMM_WORLD, &r); return r; }

// Rank 0's scratch directories, removed when the test program ends if every test passed (a
// failed run keeps them for a look).
struct ScratchDirectories {
  std::vector<std::filesystem::path> paths;
  ~ScratchDirectories() {
    if (!::testing::UnitTest::GetInstance()->Passed()) return;
    std::error_code ignored;
    for (const auto& p : paths) std::filesystem::remove_all(p, ignored);
  }
};

// A fresh directory under the temporary directory, made once per process, named for the test
// program, the rank count and rank 0's process id: test trees run at the same time (a Release
// and a sanitizer build) must not share it.
inline std::string scratch_directory(const std::string& program) {
  static ScratchDirectories made;
  long pid = getpid();
  MPI_Bcast(&pid, 1, MPI_LONG, 0, MPI_COMM_WORLD);
  const std::filesystem::path p = std::filesystem::temp_directory_path() /
                                  (program + "_" + std::to_string(world_size()) + "_" + std::to_string(pid));
  if (world_rank() == 0) {
    std::filesystem::remove_all(p);
    std::filesystem::create_directories(p);
    made.paths.push_back(p);
  }
  MPI_Barrier(MPI_COMM_WORLD);
  return p.string();
}

template <class T>
bool same_bits(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0);
}

// Step, time, every particle array, the contact histories and the cell, to the bit. The scene's
// extras are compared by each test (what they hold differs).
inline void expect_same_engine_state(const CheckpointData& a, const CheckpointData& b) {
  EXPECT_EQ(a.step, b.step);
  EXPECT_EQ(std::memcmp(&a.time, &b.time, sizeof a.time), 0);
  const Particles &p = a.particles, &q = b.particles;
  EXPECT_TRUE(same_bits(p.id, q.id)) << "ids / order";
  EXPECT_TRUE(same_bits(p.x, q.x)) << "positions at build";
  EXPECT_TRUE(same_bits(a.position_now, b.position_now)) << "positions (a rotating wall layer's phase included)";
  EXPECT_TRUE(same_bits(p.v, q.v)) << "velocities";
  EXPECT_TRUE(same_bits(p.w, q.w)) << "angular velocities";
  EXPECT_TRUE(same_bits(forces(p), forces(q))) << "forces";
  EXPECT_TRUE(same_bits(torques(p), torques(q))) << "torques";
  EXPECT_TRUE(same_bits(p.history_first, q.history_first)) << "history counts";
  ASSERT_EQ(p.history_store.size(), q.history_store.size());
  EXPECT_EQ(std::memcmp(p.history_store.data(), q.history_store.data(), p.history_store.size() * sizeof(StoredHistory)), 0)
      << "contact histories (pairs and smooth walls)";
  EXPECT_EQ(std::memcmp(&a.cell_now, &b.cell_now, sizeof a.cell_now), 0) << "cell";
}

}  // namespace rheodem::test
