#pragma once
// Observer that writes particle snapshots (owned particles of each rank) to the run file.
// On a thread team (parallel/thread_team.hpp) member 0 writes the members' particles, joined in
// member order, as one rank's; the other members hold no file and only offer theirs.
#include <memory>
#include <vector>

#include "analysis/output/run_file.hpp"
#include "engine/simulation.hpp"
#include "parallel/thread_team.hpp"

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
  // f: null on a thread team's members other than 0.
  SnapshotObserver(std::shared_ptr<RunFile> f, long every) : file_(std::move(f)) { interval = every; }
  void observe(const Simulation& sim) override {
    const SnapshotView mine = snapshot_view(sim);
    ThreadTeam* team = sim.domain().team();
    if (!team) {
      if (file_) file_->write_snapshot(sim.step_count(), sim.time(), mine);
      return;
    }
    team->at_first(sim.domain().rank(), &mine, [&](const std::vector<const SnapshotView*>& views) {
      if (file_) file_->write_snapshot(sim.step_count(), sim.time(), joined(views));
    });
  }

 private:
  SnapshotView joined(const std::vector<const SnapshotView*>& views) {
    id_.clear(); species_.clear(); radius_.clear(); x_.clear(); v_.clear(); w_.clear();
    auto append = [](auto& into, const auto& from) { into.insert(into.end(), from.begin(), from.end()); };
    for (const SnapshotView* s : views) {
      append(id_, s->id); append(species_, s->species); append(radius_, s->radius);
      append(x_, s->position); append(v_, s->velocity); append(w_, s->angular_velocity);
    }
    SnapshotView all = *views[0];
    all.id = id_; all.species = species_; all.radius = radius_;
    all.position = x_; all.velocity = v_; all.angular_velocity = w_;
    return all;
  }
  std::shared_ptr<RunFile> file_;
  // The members' particles joined (reused between snapshots).
  std::vector<std::int64_t> id_;
  std::vector<int> species_;
  std::vector<double> radius_;
  std::vector<Vec3> x_, v_, w_;
};

}  // namespace rheodem
