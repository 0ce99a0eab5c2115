#pragma once
// Observer that writes particle snapshots (owned particles of each rank) to the run file.
#include <memory>

#include "analysis/output/run_file.hpp"
#include "engine/simulation.hpp"

namespace rheodem {

inline SnapshotView snapshot_view(const Simulation& sim) {
  const Particles& p = sim.particles();
  const std::size_t n = p.n_owned;
  SnapshotView s;
  s.id = std::span(p.id.data(), n);
  s.species = std::span(p.species.data(), n);
  s.radius = std::span(p.radius.data(), n);
  s.position = std::span(p.x.data(), n);
  s.velocity = std::span(p.v.data(), n);
  s.angular_velocity = std::span(p.w.data(), n);
  s.box_length = sim.cell().length();
  s.shear_offset = sim.cell().shear_offset();
  return s;
}

class SnapshotObserver : public Observer {
 public:
  SnapshotObserver(std::shared_ptr<RunFile> f, long every) : file_(std::move(f)) { interval = every; }
  void observe(const Simulation& sim) override { file_->write_snapshot(sim.step_count(), sim.time(), snapshot_view(sim)); }

 private:
  std::shared_ptr<RunFile> file_;
};

}  // namespace rheodem
