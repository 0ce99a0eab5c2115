#pragma once
// Checkpoint/restart of the split-bottom scene (docs/checkpoints.md).
//
// Besides what every checkpoint holds (analysis/output/checkpoint.hpp: all particles, the wall
// particles among them, whose positions are the rotating layer's phase; the pair contact
// histories; the cell, here a wedge), a split-bottom checkpoint holds
//   - the smooth walls' grain-wall contact histories, stashed with their grains under negative
//     partner ids (SmoothWalls::stash_histories) and taken back by the rebuild a restart repeats;
//   - the phase, "fill" or "rotation", and its counters (SplitBottomProgress, keys "scene.*");
//   - the rotation's time-series rows and the (r, z) CG accumulator.
// The filling is checkpointed too: it is deterministic from scene.seed, and its settling test
// runs at fixed steps counted from step 0, so a checkpoint may fall anywhere in either phase.
#include <functional>
#include <memory>
#include <string>

#include "analysis/output/checkpoint.hpp"
#include "analysis/output/run_guard.hpp"
#include "cases/split_bottom/split_bottom.hpp"

namespace rheodem {

// Where a split-bottom run stands. Identical on all ranks.
struct SplitBottomProgress {
  std::string phase = "fill";  // "fill", then "rotation"
  long quiet_checks = 0;       // fill: settling tests passed in a row
  long fill_steps = 0;         // rotation: what the filling took and gave
  double fill_seconds = 0, settled_height = 0;
  long rotation_start_step = 0;
  double rotation_start_time = 0;
  // Wall seconds of the rotation before this leg of the run (0 in checkpoints that did not
  // record them). fill_seconds likewise counts the filling's legs.
  double rotation_seconds = 0;

  void save(CheckpointExtras& x) const;
  // Throws CheckpointError naming `path` for a checkpoint of another scene or an unknown phase.
  static SplitBottomProgress load(const CheckpointExtras& x, const std::string& path);
};

// The scene continuing from checkpoint `d` (read from `path`): its particles, with the pair and
// the smooth walls' contact histories, gravity and the smooth walls (not turning: the caller
// starts the rotation again in the rotation phase). Throws CheckpointError if the checkpoint
// does not fit the config (another number of wall particles).
SplitBottomSetup resume_split_bottom(const SplitBottomConfig& c, CheckpointData& d, Domain domain,
                                     const std::string& path);

// The run guard of a split-bottom run (null without options.comm): checkpoints beside
// c.output_file with the scene's `extras`, invariant checks, signals.
std::shared_ptr<RunGuard> split_bottom_guard(const SplitBottomConfig& c, const RunOptions& options,
                                             std::int64_t wall_particles,
                                             std::function<void(CheckpointExtras&)> extras);

}  // namespace rheodem
