#pragma once
// Coarse graining as post-processing: `rheodem cg RUN.h5 CONFIG` evaluates the [cg.<name>]
// definitions of CONFIG (the run's scene config, e.g. with --set cg.NAME.width=...) on every
// snapshot stored in RUN.h5 and writes /cg/<name>/NNNN (+ XDMF) into a new file.
//
// What a snapshot holds: id, species, radius, position, velocity, angular velocity, box and
// Lees-Edwards offset. Everything kinematic is therefore exact (densities, volume fraction,
// momentum, velocity, kinetic stress, strain rate) and so are coordination and fabric
// (geometry). Contact forces are re-evaluated from the stored state with empty contact
// histories: the normal spring and all dashpots are those of the run (with the snapshot's
// velocities, without the run's velocity predictor, an O(dt^2) difference), but the tangential
// spring (and a hysteretic normal law's plastic history) start from zero. The contact stress of
// post-processing thus lacks the tangential spring force, which is bounded per contact by
// mu |f_n| (1% for the default scene, mu = 0.01); live CG has no such error.
// Each stored snapshot is one sample (the interval of the definition is not used); samples start
// at the first snapshot's step + start_step.
#include <mpi.h>

#include <map>
#include <string>

#include <vector>

#include "analysis/cg/cg.hpp"
#include "contact/contact_parameters.hpp"
#include "parallel/domain.hpp"

namespace rheodem::cg {

struct PostprocessResult {
  long snapshots_read = 0;
  long samples = 0;  // summed over definitions
};

// What post-processing needs of the run's scene (cases/scene_postprocess.hpp takes it from a
// SceneConfig): the definitions, the material and contact law, the shear rate of the
// Lees-Edwards images, and the time step and skin of the pair list.
struct SnapshotScene {
  std::vector<Definition> cg;
  double density = 0, shear_rate = 0, dt = 0, skin = 0;
  ContactParams contact;
};

PostprocessResult postprocess(const std::string& run_file, const SnapshotScene& scene, const std::string& out_file,
                              const std::string& config_toml, const std::map<std::string, std::string>& build_info,
                              MPI_Comm comm, Domain domain);

}  // namespace rheodem::cg
