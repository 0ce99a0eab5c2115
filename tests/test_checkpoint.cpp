// Checkpoint and restart: a run stopped by SIGTERM at a random step and restarted ends in a
// state bitwise equal to an uninterrupted run (1 rank, and 2 ranks under mpirun); a restart on
// another rank count keeps the particle set and the contact histories and follows the
// trajectory; broken or foreign checkpoints give clear errors and change no file; kill -9
// during a checkpoint write leaves the previous one usable.
#include <gtest/gtest.h>
#include <hdf5.h>
#include <mpi.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <thread>

#include "analysis/output/checkpoint.hpp"
#include "analysis/output/run_guard.hpp"
#include "cases/simple_shear/simple_shear.hpp"
#include "core/config.hpp"
#include "cases/scene_config.hpp"
#include "tests/checkpoint_test_support.hpp"
#include "tests/expect_agree.hpp"
#include "tests/gather_state.hpp"
#include "tests/test_exit_code.hpp"

using namespace rheodem;
namespace fs = std::filesystem;

namespace {

using test::world_rank;
using test::world_size;
using test::same_bits;

// The small shear scene of checkpoint_test_support.hpp, averaged from strain 0.
const std::string kScene = test::small_shear_scene() + R"(
[steady]
min_strain = 0.0
window_strain = 0.01
)" + test::kSmallShearOutput;

std::string dir() {
  static const std::string d = test::scratch_directory("rheodem_test_checkpoint");
  return d;
}

std::string scene_toml(const std::string& output, double strain, long interval_steps) {
  std::ostringstream o;
  o << kScene << "file = \"" << output << "\"\n[run]\nstrain = " << strain << "\n[checkpoint]\ninterval_steps = "
    << interval_steps << "\n";
  return o.str();
}

struct Loaded {
  SceneConfig scene;
  std::string resolved;
};

Loaded load(const std::string& toml) {
  Config cfg = Config::from_string(toml, {}, "test.toml");
  Loaded l;
  l.scene = read_scene_config(cfg);
  l.resolved = cfg.resolved_toml();
  return l;
}

Domain world_domain() { return world_size() > 1 ? Domain(MPI_COMM_WORLD, {0, 0, 0}) : Domain{}; }

// restart_data: the checkpoint at `restart` as read and then altered by the test (default: read).
SimpleShearResult run(const std::string& output, double strain, long interval, const std::string& restart = "",
                      std::shared_ptr<CheckpointData> restart_data = nullptr) {
  const Loaded l = load(scene_toml(output, strain, interval));
  ShearRunOptions o;
  o.comm = MPI_COMM_WORLD;
  o.config_toml = l.resolved;
  if (!restart.empty()) {
    o.restart_file = restart;
    o.restart = restart_data ? restart_data : std::make_shared<CheckpointData>(read_checkpoint(restart, MPI_COMM_WORLD));
  }
  return run_simple_shear(l.scene, nullptr, world_domain(), o);
}

// Prepared once per process: compression and a short shear, ending in a checkpoint.
const std::string& prepared() {
  static const std::string path = [] {
    const SimpleShearResult r = run(dir() + "/prep.h5", 0.02, 1000000000);
    return r.checkpoint;
  }();
  return path;
}

// Everything but the config text (whose output path differs) must agree to the bit.
void expect_bitwise_equal(const CheckpointData& a, const CheckpointData& b) {
  test::expect_same_engine_state(a, b);
  EXPECT_EQ(std::memcmp(&a.last_virial, &b.last_virial, sizeof a.last_virial), 0) << "virial";
  // All but the wall seconds of the shear phase, which no two runs share.
  auto state_numbers = [](const CheckpointData& c) {
    std::map<std::string, double> n = c.extras.numbers;
    n.erase("scene.shear_seconds");
    return n;
  };
  EXPECT_EQ(state_numbers(a), state_numbers(b)) << "stress control, energy bookkeeping, counters";
  for (const auto& [k, v] : a.extras.arrays) EXPECT_TRUE(same_bits(v, b.extras.array(k))) << k;
}

}  // namespace

TEST(Checkpoint, SigtermAtRandomStepThenRestartIsBitwiseEqualToUninterrupted) {
  const std::string c0 = prepared();
  ASSERT_FALSE(c0.empty());
  const double strain = 2.0;  // ~0.2 s: room for the signal to land well inside the run
  const auto t0 = std::chrono::steady_clock::now();
  const SimpleShearResult a = run(dir() + "/A.h5", strain, 1000000000, c0);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_FALSE(a.interrupted);

  // Rank 0 receives SIGTERM at a random moment of the run; the ranks agree at the next step.
  // The moment is drawn from the uninterrupted run's duration, which a loaded machine (ctest -j,
  // sanitizers) can stretch: a run that happens to go faster may end before the signal is
  // sent. That is not an ignored signal, so it is told apart (rank 0 compares the moment it
  // sent the signal with the moment the run returned) and the try repeated, sooner.
  install_checkpoint_signal_handlers();
  std::random_device seed;
  std::mt19937 rng(seed());
  SimpleShearResult b1;
  double delay = 0;
  for (int attempt = 0;; ++attempt) {
    clear_received_signal();
    delay = std::uniform_real_distribution<double>(0.05, 0.6)(rng) * seconds / (1 << attempt);
    using clock = std::chrono::steady_clock;
    clock::time_point sent = clock::time_point::max();
    std::thread killer;
    if (world_rank() == 0)
      killer = std::thread([delay, &sent] {
        std::this_thread::sleep_for(std::chrono::duration<double>(delay));
        sent = clock::now();
        kill(getpid(), SIGTERM);
      });
    b1 = run(dir() + "/B.h5", strain, 1000000000, c0);
    const clock::time_point returned = clock::now();
    if (killer.joinable()) killer.join();
    clear_received_signal();
    int ended_first = world_rank() == 0 && !b1.interrupted && sent > returned;
    MPI_Bcast(&ended_first, 1, MPI_INT, 0, MPI_COMM_WORLD);
    if (!ended_first || attempt == 5) break;
    if (world_rank() == 0) std::printf("the run ended before the signal (%.2f s): again, sooner\n", delay);
  }
  // The signal comes at most 0.6 of the uninterrupted run's time after the start, and before
  // the run returned: a run that ends regardless did not act on it.
  ASSERT_TRUE(b1.interrupted) << "the run ignored SIGTERM sent after " << delay << " s of a " << seconds << " s run";
  EXPECT_EQ(b1.signal, SIGTERM);
  const CheckpointData mid = read_checkpoint(b1.checkpoint, MPI_COMM_WORLD);
  if (world_rank() == 0)
    std::printf("SIGTERM after %.2f s: checkpoint at step %ld (run from step %ld to %ld)\n", delay, mid.step,
                read_checkpoint_serial(c0).step, read_checkpoint_serial(a.checkpoint).step);
  const SimpleShearResult b2 = run(dir() + "/B.h5", strain, 1000000000, b1.checkpoint);
  ASSERT_FALSE(b2.interrupted);
  if (world_rank() == 0) {
    expect_bitwise_equal(read_checkpoint_serial(a.checkpoint), read_checkpoint_serial(b2.checkpoint));
    EXPECT_EQ(a.steady.mu.mean, b2.steady.mu.mean);
    EXPECT_EQ(a.steady.phi.mean, b2.steady.phi.mean);
  }
}

// 2 ranks write, 1 rank (rank 0 alone) continues: the same particles with the same histories,
// and 200 steps later the same trajectory as the 2-rank continuation up to round-off.
// A run resumed from a checkpoint reports the wall seconds of its whole shear phase: the earlier
// legs' (which the checkpoint carries) and its own; its own checkpoints carry the sum on. The
// checkpoint is told that the earlier legs took 1000 s, far more than any leg here takes, so a
// run that counted only its own leg fails.
TEST(Checkpoint, AResumedRunCountsTheShearSecondsOfEveryLeg) {
  const std::string c0 = prepared();
  ASSERT_FALSE(c0.empty());
  auto restart = std::make_shared<CheckpointData>(read_checkpoint(c0, MPI_COMM_WORLD));
  EXPECT_GT(restart->extras.number("scene.shear_seconds"), 0.0) << "the prepared run's shear leg";
  const double earlier = 1000.0;
  restart->extras.numbers["scene.shear_seconds"] = earlier;

  const auto t0 = std::chrono::steady_clock::now();
  const SimpleShearResult r = run(dir() + "/legs.h5", 0.04, 1000000000, c0, restart);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_FALSE(r.interrupted);
  EXPECT_GT(r.shear_steps, 0);
  EXPECT_GT(r.shear_seconds, earlier);
  EXPECT_LE(r.shear_seconds, earlier + wall);
  ASSERT_FALSE(r.checkpoint.empty());
  const double carried = read_checkpoint(r.checkpoint, MPI_COMM_WORLD).extras.number("scene.shear_seconds");
  EXPECT_GT(carried, earlier);
  EXPECT_LE(carried, earlier + wall);
}

TEST(Checkpoint, RestartOnAnotherRankCountKeepsParticlesAndHistories) {
  if (world_size() < 2) GTEST_SKIP() << "needs 2 ranks (ctest runs this under mpirun -np 2)";
  const std::string c0 = prepared();
  const Loaded l = load(scene_toml(dir() + "/other.h5", 1.0, 0));
  auto continue_on = [&](MPI_Comm comm, Domain dom) {
    CheckpointData d = read_checkpoint(c0, comm);
    Simulation sim = resume_simulation(d, l.scene.contact, l.scene.dt, l.scene.skin, dom);
    sim.set_streaming_profile(l.scene.shear_rate);
    return sim;
  };
  test::ParticleStates serial_state;
  double box_x = 0;
  if (world_rank() == 0) {
    Simulation serial = continue_on(MPI_COMM_SELF, Domain{});
    // Straight after the restart: every particle and contact history as written.
    const CheckpointData written = read_checkpoint_serial(c0), now = capture_checkpoint(serial);
    ASSERT_EQ(now.particles.n_owned, written.particles.n_owned);
    std::map<std::int64_t, std::size_t> at;
    for (std::size_t i = 0; i < written.particles.n_owned; ++i) at[written.particles.id[i]] = i;
    std::map<std::pair<std::int64_t, std::int64_t>, ContactHistory> hist_written, hist_now;
    for (const CheckpointData* c : {&written, &now}) {
      auto& h = c == &written ? hist_written : hist_now;
      const Particles& p = c->particles;
      for (std::size_t i = 0; i < p.n_owned; ++i)
        for (std::uint32_t k = p.history_first[i]; k < p.history_first[i + 1]; ++k)
          h[{p.id[i], p.history_store[k].partner}] = p.history_store[k].history;
    }
    for (std::size_t i = 0; i < now.particles.n_owned; ++i) {
      ASSERT_EQ(at.count(now.particles.id[i]), 1u);
      const std::size_t j = at[now.particles.id[i]];
      EXPECT_EQ(std::memcmp(&now.position_now[i], &written.position_now[j], sizeof(Vec3)), 0);
      EXPECT_EQ(std::memcmp(&now.particles.v[i], &written.particles.v[j], sizeof(Vec3)), 0);
    }
    ASSERT_GT(hist_written.size(), 50u);
    ASSERT_EQ(hist_now.size(), hist_written.size());
    for (const auto& [key, h] : hist_written) {
      ASSERT_EQ(hist_now.count(key), 1u);
      EXPECT_EQ(std::memcmp(&hist_now[key], &h, sizeof h), 0);
    }
    for (int s = 0; s < 200; ++s) serial.step();
    const Particles& p = serial.particles();
    for (std::size_t i = 0; i < p.n_owned; ++i)
      serial_state[p.id[i]] = {p.x[i].x, p.x[i].y, p.x[i].z, p.v[i].x, p.v[i].y, p.v[i].z};
    box_x = serial.cell().length().x;
  }
  Simulation parallel = continue_on(MPI_COMM_WORLD, world_domain());
  for (int s = 0; s < 200; ++s) parallel.step();
  // The parallel state, gathered by global id, against the serial one.
  const auto parallel_state = test::gather_state(parallel);
  if (world_rank() != 0) return;
  test::Difference dx;
  EXPECT_TRUE(test::states_agree(serial_state, parallel_state, 1e-10 * box_x, 3, &dx)) << "positions";
  std::printf("1-rank vs 2-rank continuation of a 2-rank checkpoint: max |dx| after 200 steps %.2e (box %.3g)\n",
              dx.largest, box_x);
}

namespace {

std::string file_bytes(const std::string& path) {
  std::stringstream s;
  s << std::ifstream(path, std::ios::binary).rdbuf();
  return s.str();
}

std::string error_reading(const std::string& path) {
  try {
    read_checkpoint(path, MPI_COMM_WORLD);
  } catch (const CheckpointError& e) {
    return e.what();
  }
  return "";
}

void set_int_attribute(const std::string& path, const char* name, int value) {
  const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  const hid_t a = H5Aopen(f, name, H5P_DEFAULT);
  H5Awrite(a, H5T_NATIVE_INT, &value);
  H5Aclose(a);
  H5Fclose(f);
}

}  // namespace

TEST(Checkpoint, TruncatedForeignAndOtherVersionFilesGiveClearErrorsAndChangeNothing) {
  const std::string c0 = prepared();
  const std::string d = dir();
  const std::string truncated = d + "/truncated.h5", version = d + "/version.h5", foreign = d + "/foreign.h5",
                    text = d + "/text.h5", missing = d + "/missing.h5";
  if (world_rank() == 0) {
    const std::string bytes = file_bytes(c0);
    std::ofstream(truncated, std::ios::binary) << bytes.substr(0, bytes.size() * 6 / 10);
    fs::copy_file(c0, version, fs::copy_options::overwrite_existing);
    set_int_attribute(version, "format_version", 99);
    const hid_t f = H5Fcreate(foreign.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    H5Gclose(H5Gcreate2(f, "time_series", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
    H5Fclose(f);
    std::ofstream(text) << "[scene]\ntype = \"simple_shear\"\n";
    // A corrupt newest checkpoint beside the output: --resume must pass over it.
    std::ofstream(d + "/prep.ckpt.999999999999.h5", std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  }
  MPI_Barrier(MPI_COMM_WORLD);
  std::map<std::string, std::string> before;
  for (const auto& e : fs::directory_iterator(d)) before[e.path().string()] = file_bytes(e.path().string());
  const std::vector<std::pair<std::string, std::vector<std::string>>> cases = {
      {truncated, {truncated}}, {version, {version, "format version 99", "reads version " + std::to_string(kCheckpointFormatVersion)}},
      {foreign, {foreign, "not a rheodem checkpoint"}}, {text, {text, "not an HDF5 file"}},
      {missing, {missing, "does not exist"}}};
  for (const auto& [path, words] : cases) {
    const std::string msg = error_reading(path);
    ASSERT_FALSE(msg.empty()) << path << " was accepted";
    for (const auto& w : words) EXPECT_NE(msg.find(w), std::string::npos) << "'" << w << "' not in: " << msg;
  }
  std::map<std::string, std::string> after;
  for (const auto& e : fs::directory_iterator(d)) after[e.path().string()] = file_bytes(e.path().string());
  EXPECT_TRUE(before == after) << "a failed read changed a file";
  EXPECT_EQ(newest_valid_checkpoint(d + "/prep.h5", MPI_COMM_WORLD), c0);
  MPI_Barrier(MPI_COMM_WORLD);  // every rank has listed the directory before rank 0 tidies it
  if (world_rank() == 0) fs::remove(d + "/prep.ckpt.999999999999.h5");
}

// Through the program: kill -9 half-way through the second checkpoint write leaves the first
// one valid (and the half-written temporary file ignored); --resume continues from it and
// finishes. A bad --restart file exits non-zero naming it and leaves the output alone.
TEST(Checkpoint, KillDuringWriteLeavesPreviousCheckpointForResume) {
  const char* exe = std::getenv("RHEODEM_EXE");
  if (!exe || world_size() > 1) GTEST_SKIP() << "needs RHEODEM_EXE (ctest sets it) and 1 rank";
  const std::string c0 = prepared();
  const std::string d = dir() + "/kill";
  fs::create_directories(d);
  const std::string out = d + "/K.h5", cfg = d + "/k.toml";
  std::ofstream(cfg) << scene_toml(out, 0.04, 40);
  const std::string base = std::string(exe) + " run " + cfg;
  const int rc = std::system(("RHEODEM_TEST_KILL_DURING_CHECKPOINT=2 " + base + " --restart " + c0 + " > " + d +
                              "/log1.txt 2>&1").c_str());
  EXPECT_NE(rc, 0);
  const CheckpointFiles files(out, 3);
  const auto left = files.existing();
  ASSERT_EQ(left.size(), 1u) << "one complete checkpoint before the kill";
  bool temp_left = false;
  for (const auto& e : fs::directory_iterator(d)) temp_left |= e.path().string().ends_with(".h5.tmp");
  EXPECT_TRUE(temp_left) << "the kill should have hit the write of the temporary file";
  const std::string first = left[0];
  EXPECT_NO_THROW(read_checkpoint_serial(first));

  // A bad restart file: exit 2, message names it, the output and the checkpoint untouched.
  const std::string output_before = file_bytes(out), ckpt_before = file_bytes(first);
  const std::string bad = d + "/bad.h5";
  std::ofstream(bad) << "not a checkpoint";
  const int rc_bad = std::system((base + " --restart " + bad + " > " + d + "/log2.txt 2>&1").c_str());
  EXPECT_EQ(WEXITSTATUS(rc_bad), 2);
  EXPECT_NE(file_bytes(d + "/log2.txt").find(bad), std::string::npos);
  EXPECT_EQ(file_bytes(out), output_before);
  EXPECT_EQ(file_bytes(first), ckpt_before);

  const int rc2 = std::system((base + " --resume > " + d + "/log3.txt 2>&1").c_str());
  const std::string log = file_bytes(d + "/log3.txt");
  EXPECT_EQ(rc2, 0) << log;
  EXPECT_NE(log.find("restart from " + first), std::string::npos) << log;
  EXPECT_NE(log.find("steady state"), std::string::npos) << log;
}

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  ::testing::InitGoogleTest(&argc, argv);
  if (world_rank() != 0) ::testing::GTEST_FLAG(output) = "";
  const int rc = test::mpi_exit_code(RUN_ALL_TESTS());
  MPI_Finalize();
  return rc;
}
