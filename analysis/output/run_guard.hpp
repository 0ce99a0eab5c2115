#pragma once
// What keeps a long run from losing work or producing garbage silently:
//   - checkpoints at an interval of steps or wall time, and on SIGTERM, SIGINT or SIGUSR1
//     (what SLURM sends before the time limit with --signal): every rank finishes the current
//     step, the ranks agree (one reduction of the flags over the simulation's domain every
//     signal_check_interval steps), write a checkpoint and the run stops; the program then exits with
//     kExitCheckpointedOnSignal.
//   - invariants every invariant_interval steps: no NaN, no particle moving more than a tenth
//     of a diameter per step relative to the shear flow, the global particle count and id set
//     unchanged. On a violation the state of the last passing check is written as a
//     checkpoint and InvariantError names the particle, its position, the step and the likely
//     cause; the program exits with kExitInvariantViolated.
#include <mpi.h>

#include <cstdint>

#include <functional>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>

#include "analysis/output/checkpoint.hpp"
#include "engine/simulation.hpp"

namespace rheodem {

// The [checkpoint] table of a scene config (cases/scene_config.cpp reads it).
struct CheckpointInputs {
  std::int64_t interval_steps = 0;    // 0: not by steps
  double interval_minutes = 0;        // wall time; 0: not by time
  std::int64_t keep = 3;              // newest checkpoints kept beside the output
  bool on_signal = true;              // SIGTERM/SIGINT/SIGUSR1: checkpoint and exit (code 3)
  std::int64_t signal_check_interval = 10;  // steps between collective signal checks
  std::int64_t invariant_interval = 100;   // steps between NaN/velocity/particle-set checks
};


inline constexpr int kExitCheckpointedOnSignal = 3;
inline constexpr int kExitInvariantViolated = 4;

struct InvariantError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Handlers for SIGTERM, SIGINT and SIGUSR1 that only record the signal.
void install_checkpoint_signal_handlers();
// The signal received since the handlers were installed (0: none).
int received_signal();
// For tests: forget a received signal.
void clear_received_signal();

// How a scene's run is guarded (checkpoints, signals, invariants) and whether it continues from
// a checkpoint (analysis/output/checkpoint.hpp).
struct RunOptions {
  MPI_Comm comm = MPI_COMM_NULL;  // MPI_COMM_NULL: no checkpoints, signals or invariant checks
  std::shared_ptr<CheckpointData> restart;  // continue from this checkpoint (null: start fresh);
  std::string restart_file;                 // its path, for messages
  std::string config_toml;        // the resolved config, stored in checkpoints
};

struct RunGuardSetup {
  CheckpointInputs inputs;
  std::string output_file;   // checkpoints go beside it
  std::string config_toml;   // stored in each checkpoint
  double max_step_fraction_of_diameter = 0.1;
  double diameter = 0;       // mean particle diameter
  double dt_over_tc = 0;     // for the diagnosis
  bool checkpoints = true;   // false: invariants only
};

class RunGuard : public Observer {
 public:
  // `extras` adds what the scene and its observers must keep (called when a checkpoint is taken).
  RunGuard(RunGuardSetup setup, MPI_Comm comm, std::function<void(CheckpointExtras&)> extras);
  void observe(const Simulation& sim) override;
  bool wants_stress() const override { return false; }  // checks particles, copies state
  // The steps of an invariant check, and those where a checkpoint may be taken (a signal or
  // wall-clock check, or the step interval reached); between them observe() reads nothing.
  bool reads_particles(long step) const override;

  bool stop_requested() const { return stop_; }
  int stopped_by_signal() const { return stop_signal_; }
  const std::string& last_checkpoint() const { return last_path_; }
  // Collective: writes a checkpoint of the current state now.
  void checkpoint(const Simulation& sim);
  // Collective, when the run has ended: with a periodic interval set and no signal served, a
  // last checkpoint, so that a finished run can be extended (a longer run on restart).
  void checkpoint_at_end(const Simulation& sim);

 private:
  CheckpointData capture(const Simulation& sim) const;
  // capture() into d, reusing its storage (the last good state, at every invariant check).
  void capture_into(const Simulation& sim, CheckpointData& d) const;
  void check_invariants(const Simulation& sim);
  bool checkpoint_due(const Simulation& sim);
  // The step tests that observe() and reads_particles() share.
  bool step_interval_reached(long step) const;
  bool invariant_check_step(long step) const;
  bool signal_check_step(long step) const;
  bool first_rank(const Simulation& sim) const;

  RunGuardSetup setup_;
  MPI_Comm comm_;
  std::function<void(CheckpointExtras&)> extras_;
  CheckpointFiles files_;
  double last_wall_ = 0;
  long last_step_ = -1;
  bool stop_ = false;
  int stop_signal_ = 0;
  std::string last_path_;
  // invariants
  bool have_reference_ = false;
  long n_reference_ = 0;
  unsigned long long id_sum_ = 0, id_square_sum_ = 0;
  std::optional<CheckpointData> last_good_;
};

}  // namespace rheodem
