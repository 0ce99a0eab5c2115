// Checkpoint/restart of the split-bottom scene (see split_bottom_checkpoint.hpp).
#include "cases/split_bottom/split_bottom_checkpoint.hpp"

#include "analysis/cg/cg.hpp"
#include "cases/split_bottom/split_bottom_fields.hpp"

namespace rheodem {

void SplitBottomProgress::save(CheckpointExtras& x) const {
  x.strings["scene.type"] = "split_bottom";
  x.strings["scene.phase"] = phase;
  x.numbers["scene.quiet_checks"] = static_cast<double>(quiet_checks);
  x.numbers["scene.fill_steps"] = static_cast<double>(fill_steps);
  x.numbers["scene.fill_seconds"] = fill_seconds;
  x.numbers["scene.settled_height"] = settled_height;
  x.numbers["scene.rotation_start_step"] = static_cast<double>(rotation_start_step);
  x.numbers["scene.rotation_start_time"] = rotation_start_time;
  x.numbers["scene.rotation_seconds"] = rotation_seconds;
}

SplitBottomProgress SplitBottomProgress::load(const CheckpointExtras& x, const std::string& path) {
  // Simple-shear checkpoints carry no scene.type; the config check names the scene as well.
  if (!x.strings.count("scene.type") || x.string("scene.type") != "split_bottom")
    throw CheckpointError("checkpoint '" + path + "' is not one of a split-bottom run");
  SplitBottomProgress p;
  p.phase = x.string("scene.phase");
  if (p.phase != "fill" && p.phase != "rotation")
    throw CheckpointError("checkpoint '" + path + "': unknown scene phase '" + p.phase + "' (allowed: fill, rotation)");
  p.quiet_checks = static_cast<long>(x.number("scene.quiet_checks"));
  p.fill_steps = static_cast<long>(x.number("scene.fill_steps"));
  p.fill_seconds = x.number("scene.fill_seconds");
  p.settled_height = x.number("scene.settled_height");
  p.rotation_start_step = static_cast<long>(x.number("scene.rotation_start_step"));
  p.rotation_start_time = x.number("scene.rotation_start_time");
  p.rotation_seconds = x.number_or("scene.rotation_seconds", 0.0);
  return p;
}

SplitBottomSetup resume_split_bottom(const SplitBottomConfig& c, CheckpointData& d, Domain domain,
                                     const std::string& path) {
  const double walls_stored = d.extras.number("scene.wall_particles");
  const auto walls_now = static_cast<std::int64_t>(wall_particles(c, c.fill_height + 2 * c.common.particles.d_max()).size());
  if (walls_stored != static_cast<double>(walls_now))
    throw CheckpointError("checkpoint '" + path + "' has " + format_number(walls_stored) +
                          " wall particles, the config makes " + std::to_string(walls_now));
  auto walls = make_smooth_walls(c);
  // The smooth walls take their contact histories back in the rebuild that resume repeats.
  Simulation sim = resume_simulation(d, c.common.contact, c.common.dt, c.common.skin, domain,
                                     [&](Simulation& s) { set_up_forces(s, c, walls); });
  return {std::move(sim), walls, walls_now};
}

std::shared_ptr<RunGuard> split_bottom_guard(const SplitBottomConfig& c, const RunOptions& options,
                                             std::int64_t wall_particles,
                                             std::function<void(CheckpointExtras&)> extras) {
  if (options.comm == MPI_COMM_NULL) return nullptr;
  RunGuardSetup g;
  g.inputs = c.common.checkpoint;
  g.output_file = c.output_file;
  g.config_toml = options.config_toml;
  g.diameter = c.common.particles.mean_diameter;
  const double tc = c.common.derived.contact_time_mean;
  g.dt_over_tc = tc > 0 ? c.common.dt / tc : 0;  // for the diagnosis of an invariant violation
  return std::make_shared<RunGuard>(g, options.comm, [extras = std::move(extras), wall_particles](CheckpointExtras& x) {
    x.numbers["scene.wall_particles"] = static_cast<double>(wall_particles);
    extras(x);
  });
}

void CGRZFields::save(CheckpointExtras& x) const { cg::save_accumulator(cg_, "split_bottom.cg", x); }
void CGRZFields::load(const CheckpointExtras& x) { cg::load_accumulator(cg_, "split_bottom.cg", x); }

}  // namespace rheodem
