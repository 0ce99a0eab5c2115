// Checkpoint/restart of the split-bottom scene on a tiny, coarse cell (~550 grains, ~100 wall
// particles, 0.12 s of rotation): restarts from a checkpoint in the filling and from one in the
// middle of the rotation (inside the CG averaging) end bitwise equal to the uninterrupted run
// (particles with the rotating wall layer, pair and smooth-wall contact histories, (r, z) CG
// accumulator, time series, band fits); on 1 rank and under mpirun on 2 ranks. With 2 ranks a
// 2-rank checkpoint also continues on 1 rank with the same particles and histories and follows
// the 2-rank trajectory. Through the program: SIGTERM gives exit 3 and a checkpoint, --resume
// finishes bitwise equal.
#include <gtest/gtest.h>
#include <mpi.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>
#include <sstream>
#include <thread>

#include "analysis/output/checkpoint.hpp"
#include "boundaries/walls.hpp"
#include "cases/split_bottom/split_bottom.hpp"
#include "cases/split_bottom/split_bottom_checkpoint.hpp"
#include "core/config.hpp"
#include "tests/checkpoint_test_support.hpp"
#include "tests/expect_agree.hpp"
#include "tests/gather_state.hpp"

using namespace rheodem;
namespace fs = std::filesystem;

namespace {

using test::world_rank;
using test::world_size;
using test::same_bits;

// Grains of 3.3 mm in a 30 degree wedge of 30..65 mm, 20 mm deep; friction 0.3 so that the
// tangential springs carry real state. Wall particles of 6 mm leave gaps through which grains
// touch the smooth walls behind them, so the smooth walls' contact histories matter too.
const char* kScene = R"(
[scene]
type = "split_bottom"
seed = 3
[particles]
mean_diameter = 3.3e-3
polydispersity = 1.5
density = 2000
[contact]
stiffness = 100
restitution = 0.469
tangential_stiffness_ratio = 0.286
rolling_stiffness_ratio = 0.286
torsion_stiffness_ratio = 0.286
tangential_viscosity_ratio = 0.286
rolling_viscosity_ratio = 0.286
torsion_viscosity_ratio = 0.286
friction = 0.3
rolling_friction = 0
[time]
dt_over_tc = 0.039
[geometry]
inner_radius = 0.030
outer_radius = 0.065
split_radius = 0.048
wedge_angle_degrees = 30
fill_height = 0.02
wall_particle_diameter = 6e-3
[drive]
revolutions_per_second = 0.5
[run]
time = 0.12
[measure]
start_time = 0.02
sample_interval = 0.01
[fill]
kinetic_energy_tolerance = 1e-3
max_time = 2.0
[checkpoint]
interval_steps = 1000
keep = 1000
[output]
quiet = true
time_series_interval = 0.01
)";

std::string dir() {
  static const std::string d = test::scratch_directory("rheodem_test_split_bottom_checkpoint");
  return d;
}

std::string toml_for(const std::string& output) { return std::string(kScene) + "file = \"" + output + "\"\n"; }

struct Loaded {
  SplitBottomConfig c;
  std::string resolved;
};

Loaded load(const std::string& output) {
  Config cfg = Config::from_string(toml_for(output), {}, "test.toml");
  Loaded l;
  l.c = read_split_bottom_config(cfg);
  l.resolved = cfg.resolved_toml();
  return l;
}

Domain world_domain() { return world_size() > 1 ? Domain(MPI_COMM_WORLD, {2, 1, 1}) : Domain{}; }

// restart_data: the checkpoint at `restart` as read and then altered by the test (default: read).
SplitBottomResult run(const std::string& output, const std::string& restart = "",
                      std::shared_ptr<CheckpointData> restart_data = nullptr) {
  const Loaded l = load(output);
  RunOptions o;
  o.comm = MPI_COMM_WORLD;
  o.config_toml = l.resolved;
  if (!restart.empty()) {
    o.restart_file = restart;
    o.restart = restart_data ? restart_data : std::make_shared<CheckpointData>(read_checkpoint(restart, MPI_COMM_WORLD));
  }
  return run_split_bottom(l.c, nullptr, world_domain(), o);
}

// The uninterrupted run, once per process; its checkpoints every 1000 steps are kept.
const SplitBottomResult& whole() {
  static const SplitBottomResult r = run(dir() + "/whole.h5");
  return r;
}

long wall_histories(const CheckpointData& d) {
  long n = 0;
  for (const StoredHistory& h : d.particles.history_store) n += h.partner < 0;
  return n;
}

// Everything but wall-clock figures and the config text (whose output path differs).
void expect_bitwise_equal(const CheckpointData& a, const CheckpointData& b) {
  test::expect_same_engine_state(a, b);
  for (const auto& [k, v] : a.extras.numbers) {
    if (!k.ends_with("seconds")) { EXPECT_EQ(v, b.extras.number(k)) << k; }
  }
  EXPECT_EQ(a.extras.strings, b.extras.strings);
  EXPECT_EQ(a.extras.arrays.size(), b.extras.arrays.size());
  for (const auto& [k, v] : a.extras.arrays) EXPECT_TRUE(same_bits(v, b.extras.array(k))) << k;
}

void expect_same_bands(const SplitBottomResult& a, const SplitBottomResult& b) {
  ASSERT_EQ(a.bands.size(), b.bands.size());
  for (std::size_t k = 0; k < a.bands.size(); ++k) {
    EXPECT_EQ(a.bands[k].centre, b.bands[k].centre) << k;
    EXPECT_EQ(a.bands[k].width, b.bands[k].width) << k;
  }
  ASSERT_EQ(a.local.size(), b.local.size());
  for (std::size_t k = 0; k < a.local.size(); ++k) {
    EXPECT_EQ(a.local[k].mu, b.local[k].mu) << k;
    EXPECT_EQ(a.local[k].phi, b.local[k].phi) << k;
  }
  EXPECT_EQ(a.settled_height, b.settled_height);
  EXPECT_EQ(a.final_count, b.final_count);
}

// The kept checkpoints of the uninterrupted run, oldest first, with their phase.
std::vector<std::pair<std::string, CheckpointData>> checkpoints_of_whole() {
  std::vector<std::pair<std::string, CheckpointData>> out;
  const auto paths = CheckpointFiles(dir() + "/whole.h5", 1000).existing();
  for (auto it = paths.rbegin(); it != paths.rend(); ++it) out.emplace_back(*it, read_checkpoint_serial(*it));
  return out;
}

}  // namespace

TEST(SplitBottomCheckpoint, RestartsInFillingAndRotationAreBitwiseEqualToTheUninterruptedRun) {
  const SplitBottomResult& a = whole();
  ASSERT_FALSE(a.checkpoint.empty());
  ASSERT_EQ(a.final_count, a.grains + a.wall_particles);
  const auto all = checkpoints_of_whole();
  const CheckpointData last = read_checkpoint_serial(a.checkpoint);
  std::string in_fill, in_rotation;
  for (const auto& [path, d] : all) {
    const std::string phase = d.extras.string("scene.phase");
    if (phase == "fill") in_fill = path;  // the last one of the filling
    if (phase == "rotation" && in_rotation.empty() && d.extras.array("split_bottom.cg.meta")[0] > 2 &&
        d.step < last.step)
      in_rotation = path;  // the first one with a few CG samples in
  }
  ASSERT_FALSE(in_fill.empty()) << "no checkpoint in the filling";
  ASSERT_FALSE(in_rotation.empty()) << "no checkpoint inside the CG averaging";
  const CheckpointData rot = read_checkpoint_serial(in_rotation);
  EXPECT_GT(wall_histories(rot), 10) << "grains touching the smooth walls";
  if (world_rank() == 0)
    std::printf("%zu checkpoints; restarts from step %ld (filling) and %ld (rotation, %g CG samples, %ld wall "
                "contacts), final step %ld\n", all.size(), read_checkpoint_serial(in_fill).step, rot.step,
                rot.extras.array("split_bottom.cg.meta")[0], wall_histories(rot), last.step);

  const SplitBottomResult from_fill = run(dir() + "/from_fill.h5", in_fill);
  const SplitBottomResult from_rotation = run(dir() + "/from_rotation.h5", in_rotation);
  for (const SplitBottomResult* r : {&from_fill, &from_rotation}) {
    ASSERT_FALSE(r->interrupted);
    expect_bitwise_equal(last, read_checkpoint_serial(r->checkpoint));
    expect_same_bands(a, *r);
  }
}

// A resumed run reports the wall seconds of every leg of each phase: its checkpoints count the
// phase's seconds so far, and a run resumed in the rotation adds its own to the earlier legs'.
// The checkpoint is told that the earlier rotation took 1000 s, far more than any leg here, so a
// run that counted only its own leg fails.
TEST(SplitBottomCheckpoint, AResumedRunCountsTheSecondsOfEveryLeg) {
  const SplitBottomResult& a = whole();
  ASSERT_FALSE(a.checkpoint.empty());
  std::string in_rotation;
  for (const auto& [path, d] : checkpoints_of_whole()) {
    if (d.extras.string("scene.phase") == "fill") {
      EXPECT_GT(d.extras.number("scene.fill_seconds"), 0.0) << path << ": the filling so far";
    } else if (in_rotation.empty()) {
      in_rotation = path;
      EXPECT_GT(d.extras.number("scene.rotation_seconds"), 0.0) << path << ": the rotation so far";
    }
  }
  ASSERT_FALSE(in_rotation.empty());
  const double earlier = 1000.0;
  auto restart = std::make_shared<CheckpointData>(read_checkpoint(in_rotation, MPI_COMM_WORLD));
  restart->extras.numbers["scene.rotation_seconds"] = earlier;
  const auto t0 = std::chrono::steady_clock::now();
  const SplitBottomResult r = run(dir() + "/legs.h5", in_rotation, restart);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_FALSE(r.interrupted);
  EXPECT_GT(r.rotation_seconds, earlier);
  EXPECT_LE(r.rotation_seconds, earlier + wall);
  EXPECT_GT(r.particle_steps_per_second, 1e3) << "this leg's rate, not the rate over all legs";
  ASSERT_FALSE(r.checkpoint.empty());
  const double carried = read_checkpoint(r.checkpoint, MPI_COMM_WORLD).extras.number("scene.rotation_seconds");
  EXPECT_GT(carried, earlier);
  EXPECT_LE(carried, earlier + wall);
}

// 2 ranks write, rank 0 alone continues: the same particles with the same pair and wall
// histories, and 200 steps later the same trajectory as the 2-rank continuation up to round-off.
TEST(SplitBottomCheckpoint, RestartOnAnotherRankCountKeepsParticlesAndHistories) {
  if (world_size() < 2) GTEST_SKIP() << "needs 2 ranks (ctest runs this under mpirun -np 2)";
  whole();
  std::string path;
  for (const auto& [p, d] : checkpoints_of_whole())
    if (d.extras.string("scene.phase") == "rotation" && path.empty()) path = p;
  ASSERT_FALSE(path.empty());
  const Loaded l = load(dir() + "/other.h5");
  auto continue_on = [&](MPI_Comm comm, Domain dom) {
    CheckpointData d = read_checkpoint(path, comm);
    SplitBottomSetup s = resume_split_bottom(l.c, d, dom, path);
    start_rotation(s, l.c.omega);
    return s;
  };
  test::ParticleStates serial_state;
  if (world_rank() == 0) {
    SplitBottomSetup serial = continue_on(MPI_COMM_SELF, Domain{});
    const CheckpointData written = read_checkpoint_serial(path), now = capture_checkpoint(serial.sim);
    auto histories = [](const CheckpointData& c) {
      std::map<std::pair<std::int64_t, std::int64_t>, ContactHistory> h;
      const Particles& p = c.particles;
      for (std::size_t i = 0; i < p.n_owned; ++i)
        for (std::uint32_t k = p.history_first[i]; k < p.history_first[i + 1]; ++k)
          h[{p.id[i], p.history_store[k].partner}] = p.history_store[k].history;
      return h;
    };
    const auto hw = histories(written), hn = histories(now);
    EXPECT_EQ(now.particles.n_owned, written.particles.n_owned);
    EXPECT_GT(wall_histories(written), 10);
    ASSERT_EQ(hn.size(), hw.size());
    for (const auto& [key, h] : hw) {
      ASSERT_EQ(hn.count(key), 1u) << key.first << " " << key.second;
      EXPECT_EQ(std::memcmp(&hn.at(key), &h, sizeof h), 0);
    }
    serial.sim.run(200);
    const Particles& p = serial.sim.particles();
    for (std::size_t i = 0; i < p.n_owned; ++i) serial_state[p.id[i]] = {p.x[i].x, p.x[i].y, p.x[i].z, 0, 0, 0};
  }
  SplitBottomSetup parallel = continue_on(MPI_COMM_WORLD, world_domain());
  parallel.sim.run(200);
  const auto parallel_state = test::gather_state(parallel.sim);
  if (world_rank() != 0) return;
  test::Difference dx;
  // Each component within 1e-10 R_o / sqrt(3): the displacement's length within 1e-10 R_o.
  EXPECT_TRUE(test::states_agree(serial_state, parallel_state, 1e-10 * l.c.outer_radius / std::sqrt(3.0), 3, &dx))
      << "positions";
  std::printf("1-rank vs 2-rank continuation of a 2-rank split-bottom checkpoint: max |dx| after 200 steps %.2e m\n",
              dx.largest);
}

// Through the program: SIGTERM once the rotation has begun gives exit code 3 and a checkpoint;
// --resume finishes with exit 0 and ends bitwise equal to the uninterrupted in-process run.
TEST(SplitBottomCheckpoint, SigtermCheckpointsAndResumeFinishesBitwiseEqual) {
  const char* exe = std::getenv("RHEODEM_EXE");
  if (!exe || world_size() > 1) GTEST_SKIP() << "needs RHEODEM_EXE (ctest sets it) and 1 rank";
  const SplitBottomResult& a = whole();
  const std::string d = dir() + "/program";
  fs::create_directories(d);
  const std::string out = d + "/S.h5", cfg = d + "/s.toml", log = d + "/log1.txt";
  std::ofstream(cfg) << toml_for(out);
  // Output on, to see the filling end: the signal goes in during the rotation.
  const std::string cmd = std::string(exe) + " run " + cfg + " --set output.quiet=false";
  const std::string line_buffered = "stdbuf -oL " + cmd;  // "filled:" reaches the log at once
  const pid_t pid = fork();
  if (pid == 0) {
    execl("/bin/sh", "sh", "-c", ("exec " + line_buffered + " > " + log + " 2>&1").c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  auto log_has = [&](const std::string& what) {
    std::ifstream in(log);
    std::stringstream s;
    s << in.rdbuf();
    return s.str().find(what) != std::string::npos;
  };
  int status = 0;
  bool signalled = false;
  for (int k = 0; k < 4000 && waitpid(pid, &status, WNOHANG) == 0; ++k) {
    if (!signalled && log_has("filled:")) {
      kill(pid, SIGTERM);
      signalled = true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  if (!signalled) kill(pid, SIGKILL);
  waitpid(pid, &status, 0);
  ASSERT_TRUE(signalled) << "the filling never ended";
  // The rotation runs thousands of steps after "filled:", and the run loop looks at the signal
  // every step: a run killed by the signal (no handler) or finished regardless (a loop that
  // ignores it) is a failure, not bad luck.
  ASSERT_FALSE(WIFSIGNALED(status)) << "killed by signal " << WTERMSIG(status) << ": SIGTERM was not handled";
  ASSERT_TRUE(WIFEXITED(status));
  ASSERT_NE(WEXITSTATUS(status), 0) << "the run finished after SIGTERM: the signal was not served";
  EXPECT_EQ(WEXITSTATUS(status), 3) << "exit code after SIGTERM";
  EXPECT_TRUE(log_has("SIGTERM received: checkpoint"));
  const auto written = CheckpointFiles(out, 1000).existing();
  ASSERT_FALSE(written.empty());
  EXPECT_EQ(read_checkpoint_serial(written.front()).extras.string("scene.phase"), "rotation");

  const int rc = std::system((cmd + " --resume > " + d + "/log2.txt 2>&1").c_str());
  EXPECT_EQ(WEXITSTATUS(rc), 0);
  const auto after = CheckpointFiles(out, 1000).existing();
  expect_bitwise_equal(read_checkpoint_serial(a.checkpoint), read_checkpoint_serial(after.front()));
  EXPECT_TRUE(fs::exists(d + "/S.before_step_" + std::to_string(read_checkpoint_serial(written.front()).step) + ".h5"));
}
