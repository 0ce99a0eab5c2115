#pragma once
// Scene 1: stress-controlled (or constant-volume) simple shear in a Lees-Edwards box.
// Preparation: random insertion at low volume fraction, isotropic compression to the target
// pressure (or volume fraction), then shear from an affine velocity profile.
#include <memory>
#include <string>

#include "analysis/run_file.hpp"
#include "analysis/time_series.hpp"
#include "core/scene_config.hpp"
#include "parallel/domain.hpp"

namespace rheodem {

struct SimpleShearResult {
  SteadyState steady;
  long preparation_steps = 0, shear_steps = 0;
  double preparation_seconds = 0, shear_seconds = 0;
};

// `domain` decomposes the box over MPI ranks (default: serial).
SimpleShearResult run_simple_shear(const SceneConfig& s, std::shared_ptr<RunFile> file, Domain domain = {});

}  // namespace rheodem
