#pragma once
// The resolved, validated inputs of a scene: physical parameters in, derived quantities
// (dashpots, contact times, time step, I, p*) computed once here and recorded in the config.
#include <array>
#include <cstdint>
#include <string>

#include "boundaries/stress_control.hpp"
#include "contact/contact_parameters.hpp"
#include "core/config.hpp"

namespace rheodem {

struct ParticleInputs {
  std::int64_t count = 0;
  double mean_diameter = 0;
  double polydispersity = 1;  // w = r_max / r_min, diameters uniform in [d_min, w d_min]
  double density = 0;
  std::string start_file;     // optional: "id x y z radius vx vy vz" rows (see shared/bench)
  double d_min() const { return 2.0 * mean_diameter / (1.0 + polydispersity); }
  double d_max() const { return polydispersity * d_min(); }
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

  // output
  std::string output_file;
  std::int64_t time_series_interval = 0;  // steps
  std::int64_t snapshot_interval = 0;     // steps; 0: none
  bool quiet = false;
};

// The inputs every scene shares: scene type and seed, particles, contact law, time step, ranks,
// skin. Scenes other than simple shear read their own keys after it, then reject unknown keys.
SceneConfig read_scene_inputs(Config& cfg);

// Reads and validates everything the scene needs; throws ConfigError naming key, value and
// what is allowed. Afterwards unknown keys are rejected.
SceneConfig read_scene_config(Config& cfg);

// Human-readable start-up summary: derived and literal parameters, dt/t_c, I, p*.
std::string describe(const SceneConfig& s);

}  // namespace rheodem
