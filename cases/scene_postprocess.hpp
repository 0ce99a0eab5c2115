#pragma once
// Coarse-graining a scene's stored snapshots (`rheodem cg`): the scene's config handed down to
// analysis/cg/cg_post.hpp as the data it needs.
#include "analysis/cg/cg_post.hpp"
#include "cases/scene_config.hpp"

namespace rheodem::cg {

inline SnapshotScene snapshot_scene(const SceneConfig& s) {
  return {s.cg, s.particles.density, s.shear_rate, s.dt, s.skin, s.contact};
}

inline PostprocessResult postprocess(const std::string& run_file, const SceneConfig& scene, const std::string& out_file,
                                     const std::string& config_toml,
                                     const std::map<std::string, std::string>& build_info, MPI_Comm comm,
                                     Domain domain) {
  return postprocess(run_file, snapshot_scene(scene), out_file, config_toml, build_info, comm, std::move(domain));
}

}  // namespace rheodem::cg
