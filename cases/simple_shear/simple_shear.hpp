#pragma once
// Scene 1: stress-controlled (or constant-volume) simple shear in a Lees-Edwards box.
// Preparation: random insertion at low volume fraction, isotropic compression to the target
// pressure (or volume fraction), then shear from an affine velocity profile.
#include <memory>
#include <string>

#include "analysis/output/checkpoint.hpp"
#include "analysis/output/run_file.hpp"
#include "analysis/output/run_guard.hpp"
#include "analysis/series/time_series.hpp"
#include "cases/scene_config.hpp"
#include "parallel/domain.hpp"

namespace rheodem {

struct SimpleShearResult {
  SteadyState steady;
  bool interrupted = false;      // stopped by a signal after writing `checkpoint`
  int signal = 0;
  std::string checkpoint;        // the last checkpoint written ("" if none)
  long resumed_from_step = -1;   // step of the checkpoint the run continued from (-1: fresh)
  long preparation_steps = 0, shear_steps = 0;
  double preparation_seconds = 0, shear_seconds = 0;
  std::string stopped_by;        // "target_error", "strain_cap" or "strain" (analysis/series/target_error.hpp)
};

// Checkpoints cover the shear phase (the preparation is repeated from the seed if a run stops
// before); see RunOptions in analysis/output/run_guard.hpp.
using ShearRunOptions = RunOptions;

// `domain` decomposes the box over MPI ranks (default: serial).
SimpleShearResult run_simple_shear(const SceneConfig& s, std::shared_ptr<RunFile> file, Domain domain = {},
                                   const ShearRunOptions& options = {});


}  // namespace rheodem
