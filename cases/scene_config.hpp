#pragma once
// The resolved, validated inputs of a scene: physical parameters in, derived quantities
// (dashpots, contact times, time step, I, p*) computed once here and recorded in the config.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "analysis/cg/cg.hpp"
#include "analysis/output/run_guard.hpp"
#include "analysis/series/target_error.hpp"
#include "boundaries/stress_control.hpp"
#include "contact/contact_parameters.hpp"
#include "contact/kernel_isa.hpp"
#include "core/config.hpp"

namespace rheodem {

struct ParticleInputs {
  std::int64_t count = 0;
  double mean_diameter = 0;   // number mean
  // "uniform": diameters uniform in [d_min, w d_min], w = polydispersity = r_max / r_min.
  // "bidisperse": large_count spheres of d_max = size_ratio d_min, the rest of d_min, with
  // large_count set by the large spheres' share of the solid volume.
  std::string distribution = "uniform";
  double polydispersity = 1;
  double size_ratio = 1;
  double large_volume_share = 0.5;
  std::int64_t large_count = 0;
  double density = 0;
  std::string start_file;     // optional: "id x y z radius vx vy vz" rows (see bench/data)
  double d_min() const {
    if (distribution == "uniform") return 2.0 * mean_diameter / (1.0 + polydispersity);
    const double f_large = double(large_count) / double(count);
    return mean_diameter / (1.0 - f_large + f_large * size_ratio);
  }
  double d_max() const { return (distribution == "uniform" ? polydispersity : size_ratio) * d_min(); }
};

struct ContactDerived {
  double mean_pair_mass = 0;         // reduced mass of two mean-size particles
  double contact_time_mean = 0;      // t_c of the mean pair
  double contact_time_min = 0;       // undamped t_c of the smallest pair (the dt rule uses it)
  double restitution_mean = 0;       // restitution actually implied for the mean pair
  double normal_dashpot_mean = 0;    // gamma_n in kg/s for the mean pair
  double listed_normal_viscosity = -1;  // a literal table value, printed for comparison (-1: none)
};

struct SceneConfig {
  std::string type;
  std::uint64_t seed = 1;
  ParticleInputs particles;
  ContactParams contact;
  ContactDerived derived;
  double dt = 0;
  double skin = 0;
  bool velocity_predictor = true;
  std::array<int, 3> ranks{0, 0, 0};  // MPI ranks per axis, 0 = automatic (MPI_Dims_create)
  bool balance = true;                // move the ranks' planes to equal particle counts (Domain::balance)
  bool balance_by_time = false;       // ... to equal measured work times instead (parallel.balance_by)
  bool shared_memory_halo = true;     // halo messages through shared memory on one node (SharedMailbox)
  std::string threads = "auto";       // parallel.threads: "domains", "shared" or "auto" (app/main.cpp)
  KernelIsa kernel = best_kernel_isa();  // the pair kernel's instruction set (parallel.kernel)

  // simple shear
  std::string shear_mode;     // "stress_controlled" or "constant_volume"
  double shear_rate = 0;
  double pressure = 0;        // target sigma_yy (stress control) and preparation pressure
  double p_star = 0, inertial_number = 0;
  double volume_fraction = 0; // constant-volume runs: the packing fraction
  StressControlParams stress_control;
  double insertion_volume_fraction = 0.3;
  double compression_tolerance = 0.01;   // |p/p_target - 1| to end the isotropic compression
  double strain = 0;          // shear strain to run after preparation

  // steady state
  double steady_min_strain = 0, steady_window_strain = 0;
  double steady_tolerance = 0; // allowed relative drift of p, mu, phi over the window
  TargetError steady_target;   // empty: run the fixed run.strain

  // output
  std::string output_file;
  std::int64_t time_series_interval = 0;  // steps
  std::int64_t snapshot_interval = 0;     // steps; 0: none
  bool quiet = false;
  CheckpointInputs checkpoint;

  // Inputs that run but lie outside the range the rheology model (docs/science.md) is valid for.
  std::vector<std::string> warnings;

  // coarse graining: [cg.<name>] tables, evaluated live (analysis/cg/cg.hpp)
  std::vector<cg::Definition> cg;
};

// The key tables of the readers below (core/config_keys.hpp; `rheodem keys` prints them).
struct KeyTable;
const KeyTable& scene_keys();         // scene, particles, contact, time, parallel, neighbor
const KeyTable& simple_shear_keys();  // shear, stress_control, preparation, run, steady, output
const KeyTable& checkpoint_keys();    // [checkpoint]

// The inputs every scene shares: scene type and seed, particles, contact law, time step, ranks,
// skin. Scenes other than simple shear read their own keys after it, then reject unknown keys.
SceneConfig read_scene_inputs(Config& cfg);
// The [checkpoint] table into s.checkpoint (every scene that writes checkpoints reads it).
void read_checkpointing(Config& cfg, SceneConfig& s);

// Reads and validates everything the scene needs; throws ConfigError naming key, value and
// what is allowed. Afterwards unknown keys are rejected.
SceneConfig read_scene_config(Config& cfg);

// Human-readable start-up summary: derived and literal parameters, dt/t_c, I, p*.
std::string describe(const SceneConfig& s);

}  // namespace rheodem
