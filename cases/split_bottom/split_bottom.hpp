#pragma once
// Scene 2: the split-bottom ring shear cell (docs/science.md), simulated in a wedge
// 0 <= phi < opening with rotational periodic faces.
//
//   - grains between a fixed inner cylinder (R_i) and an outer cylinder (R_o) rotating at
//     Omega, on a bottom split at R_s: inner disc fixed, outer ring rotating with the cylinder
//   - rough walls: one layer of attached particles on each wall (fixed or rotating rigidly),
//     smooth geometric walls behind them (boundaries/walls.hpp)
//   - gravity along -z; filling by random insertion and settling; then rotation
//   - measurements on an (r, z) grid averaged over angle and time (split_bottom_fields.hpp),
//     erf fit of omega(r)/Omega at each height (erf_fit.hpp)
#include <memory>
#include <string>
#include <vector>

#include "analysis/output/run_file.hpp"
#include "analysis/output/run_guard.hpp"
#include "core/periodic_cell.hpp"
#include "boundaries/walls.hpp"
#include "engine/simulation.hpp"
#include "core/config.hpp"
#include "core/particles.hpp"
#include "cases/scene_config.hpp"
#include "parallel/domain.hpp"

namespace rheodem {

struct SplitBottomConfig {
  SceneConfig common;  // particles, contact, time step, seed, ranks, skin
  // geometry (SI units)
  double inner_radius = 0.0147, outer_radius = 0.110, split_radius = 0.085;
  double opening = 0;                // radians
  double fill_height = 0.04;         // target H (0: from particles.count)
  std::int64_t count = 0;            // N (0: from the height)
  double fill_volume_fraction = 0.6; // to turn H into N (and back)
  double insertion_volume_fraction = 0.25;
  double wall_particle_diameter = 0;
  double wall_tile = 0;              // radians; wall rings repeat per tile of this angle (0: the opening)
  double gravity = 9.81;
  double omega = 0;                  // rad/s
  // phases
  double settle_kinetic_energy = 1e-6;  // settled when KE per grain < this * m g d (mean grain)
  double settle_max_time = 5;           // s
  double rotation_time = 0;             // s of rotation after filling
  double measure_start = 0;             // s after the rotation starts: averaging window begins
  double sample_interval = 0;           // s between field samples
  double series_interval = 0;           // s between time-series rows
  // (r, z) grid and band analysis
  int bins_r = 0, bins_z = 0;
  double cg_width = 0;               // Gaussian CG kernel width w (m)
  double band_rate_fraction = 0.5;   // band centre: strain rate > this * maximum at that height
  std::string output_file;
  bool quiet = false;
};

// The keys read_split_bottom_config reads, with defaults and ranges (`rheodem keys`).
const KeyTable& split_bottom_keys();
// Reads the split-bottom scene (scene.type = "split_bottom"); rejects unknown keys.
SplitBottomConfig read_split_bottom_config(Config& cfg);
std::string describe(const SplitBottomConfig& c);

// The wedge's cell: bounding box of the sector (walls included) up to `top`.
PeriodicCell split_bottom_cell(const SplitBottomConfig& c, double top);

// The rough wall layers (fixed and rotating particles, ids from 0) up to height `top`.
Particles wall_particles(const SplitBottomConfig& c, double top);
// Adds `count` grains at random, non-overlapping (also across the periodic faces and with
// the wall particles), in the wedge between the walls, for z in [z_lo, z_hi]; ids follow on.
void insert_grains(Particles& p, const SplitBottomConfig& c, std::int64_t count, double z_lo, double z_hi,
                   std::uint64_t seed);
// N from H (fill_volume_fraction of the annular sector), or H from N.
std::int64_t grains_for_height(const SplitBottomConfig& c, double height);
double height_for_grains(const SplitBottomConfig& c, std::int64_t count);

// The scene before filling: walls, grains at insertion density, gravity, smooth walls.
struct SplitBottomSetup {
  Simulation sim;
  std::shared_ptr<SmoothWalls> walls;
  std::int64_t wall_particles = 0;
};
SplitBottomSetup build_split_bottom(const SplitBottomConfig& c, Domain domain = {});
// The smooth walls behind the rough layers (not turning yet), and what build_split_bottom sets
// on the simulation besides its particles: velocity predictor, gravity, those walls.
std::shared_ptr<SmoothWalls> make_smooth_walls(const SplitBottomConfig& c);
void set_up_forces(Simulation& sim, const SplitBottomConfig& c, const std::shared_ptr<SmoothWalls>& walls);
// The outer cylinder, the outer bottom ring and their rough layers turn at omega from now on.
void start_rotation(SplitBottomSetup& setup, double omega);

struct BandFit {
  double z = 0;
  double centre = 0, centre_err = 0, width = 0, width_err = 0;
  bool ok = false;
};

// Local rheology in the band centre at one height: averages over the cells whose strain rate
// exceeds band_rate_fraction of the largest at that height.
struct LocalRheology {
  double z = 0;
  int cells = 0;
  double strain_rate = 0, I = 0, p_star = 0, phi = 0, mu = 0, C = 0;
};

struct SplitBottomResult {
  bool interrupted = false;      // stopped by a signal after writing `checkpoint`
  int signal = 0;
  std::string checkpoint;        // the last checkpoint written ("" if none)
  long resumed_from_step = -1;   // step of the checkpoint the run continued from (-1: fresh)
  std::int64_t grains = 0, wall_particles = 0;
  long final_count = 0;  // particles in the simulation at the end (all ranks): grains + walls
  double target_height = 0, settled_height = 0;
  long fill_steps = 0, rotation_steps = 0;
  double fill_seconds = 0, rotation_seconds = 0;
  double particle_steps_per_second = 0;  // rotation phase, all particles (walls included)
  std::vector<BandFit> bands;            // per height bin of the grid
  BandFit surface, mid_height;
  std::vector<LocalRheology> local;      // per height bin
};

struct RZFields;
// I, p*, phi, mu, C of the CG fields averaged over the band-centre nodes of each height.
std::vector<LocalRheology> band_centre_rheology(const RZFields& f, double rate_fraction);
// /split_bottom in the run file: fields on the grid, band fits, local rheology, cost.
void write_split_bottom_output(const std::shared_ptr<RunFile>& file, const SplitBottomConfig& c,
                               const SplitBottomResult& r, const RZFields& f);

// Torque about the axis (N m, in the simulated wedge) exerted by the grains on the fixed walls
// (inner cylinder and inner bottom disc) and on the rotating ones (outer cylinder and outer
// bottom ring), each its rough particle layer plus the smooth wall behind it. In steady state
// they balance, fixed = -rotating within fluctuations (gravity has no torque about z); the
// full ring's torque is 2 pi / opening times these.
struct WallTorques {
  double fixed = 0, rotating = 0;
};
// This rank's share, from the forces of the last evaluation: (x x f + t)_z of the owned wall
// particles and the smooth walls' reaction torques (walls built by build_split_bottom: the
// inner cylinder first, then the outer one; one split floor).
WallTorques local_wall_torques(const Simulation& sim, const SmoothWalls& walls);

// Integrates the wall torques over time (trapezoid rule over every step, the rule by which
// velocity Verlet changes the grains' angular momentum), so that a time-series row carries the
// mean torque since the previous row rather than one noisy instant.
class WallTorqueMeter : public Observer {
 public:
  // Starts at sim's current step, from its current forces.
  WallTorqueMeter(std::shared_ptr<const SmoothWalls> walls, const Simulation& sim);
  void observe(const Simulation& sim) override;
  bool wants_stress() const override { return false; }
  // Mean torques since the start or the previous call; the instantaneous ones if no time has
  // passed. Every step's torques are summed over ranks (collective, in observe), so the state
  // is the same on every rank and a checkpoint holds it exactly.
  WallTorques take_mean(const Simulation& sim);
  // The time integral since the start or the previous take_mean.
  WallTorques integral() const { return integral_; }
  void save(CheckpointExtras& x) const;
  void load(const CheckpointExtras& x);

 private:
  std::shared_ptr<const SmoothWalls> walls_;
  WallTorques last_, integral_;
  long last_step_ = 0;
  double since_ = 0;
};

// With options.comm set the run is guarded: checkpoints (at c.common.checkpoint's interval, on
// SIGTERM/SIGINT/SIGUSR1, in the filling and the rotation phase), invariant checks; with
// options.restart it continues from that checkpoint (cases/split_bottom/split_bottom_checkpoint.hpp).
SplitBottomResult run_split_bottom(const SplitBottomConfig& c, std::shared_ptr<RunFile> file, Domain domain = {},
                                   const RunOptions& options = {});

}  // namespace rheodem
