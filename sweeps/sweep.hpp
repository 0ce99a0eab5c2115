#pragma once
// A rheology sweep: a base scene config per variant (w = 2, w = 3, ...) and a grid or list of
// points in (target I or shear rate) x p*. Each point is an ordinary `rheodem run CONFIG --set
// key=value ... -o FILE.h5`; the sweep only names the runs, the runners (cluster/) execute them.
//
// Sweep file (TOML):
//   [sweep]
//   name = "simple_shear_default"
//   output_dir = "sweeps/simple_shear_default"     # run files go here (relative to the cwd)
//   set = { "particles.count" = 2048, "run.strain" = 3.0 }   # overrides for every point
//   table = "docs/results/simple_shear_sweep.csv"  # optional: rows of finished points are kept here
//   [[variant]]
//   name = "w2"
//   config = "cases/simple_shear/default.toml"       # relative to the cwd
//   inertial_number = [0.01, 0.1]    # or shear_rate = [...]; grid with p_star
//   p_star = [0.0025, 0.01]
//   points = [{ inertial_number = 0.3, p_star = 0.05 }]  # optional extra points (or instead of a grid)
//   set = { "steady.min_strain" = 0.5 }                    # overrides for this variant
#include <string>
#include <vector>

namespace rheodem {

struct SweepPoint {
  std::string variant;            // e.g. "w2"
  std::string name;               // unique, e.g. "w2_I0.01_ps0.0025"; the run file is name + ".h5"
  std::string config;             // base scene config path
  std::string rate_key;           // "shear.inertial_number" or "shear.shear_rate"
  double rate = 0;                // value of rate_key
  double p_star = 0;
  std::vector<std::string> sets;  // every --set of this run, in order (sweep, variant, point)
  std::string run_file;           // output_dir/name.h5
  // Resolved from the point's full scene config (for the table and the cost estimate):
  long long particles = 0;
  double polydispersity = 0, mean_diameter = 0, shear_rate = 0, inertial_number = 0, strain = 0;
  double steps = 0;               // shear steps = strain / (shear_rate dt); strain is the cap with targets
  double min_strain = 0, window_strain = 0;          // steady.min_strain, steady.window_strain
  double target_mu = 0, target_phi = 0, target_C = 0;  // steady.target_error (0: none)
  bool in_table = false;          // the sweep's table already holds this point's row
  bool has_targets() const { return target_mu > 0 || target_phi > 0 || target_C > 0; }
};

struct Sweep {
  std::string name;
  std::string source;             // the sweep file's path
  std::string output_dir;
  // sweep.table: the committed table (CSV) that keeps each finished point's row, so that a sweep
  // spans machines; "" if none. Its rows also calibrate the cost estimate of target-error runs.
  std::string table;
  std::vector<SweepPoint> points;
};

// Reads and validates a sweep file (every point's scene config is resolved, so a bad key or value
// fails here, before anything runs). `output_dir` non-empty replaces the file's output_dir.
// Throws ConfigError naming the key, the value and what is allowed.
// `table` non-empty replaces the file's sweep.table.
Sweep read_sweep(const std::string& path, const std::string& output_dir = "", const std::string& table = "");

// Estimated single-core seconds of a point: preparation plus shear steps times N times
// `seconds_per_particle_step` (measured: 2.4e-7 s at w = 2, docs/sweeps.md).
double estimated_core_seconds(const SweepPoint& p, double seconds_per_particle_step);
// The same for a run of `strain` (e.g. the expected stop of a target-error run) instead of the cap.
double estimated_core_seconds(const SweepPoint& p, double seconds_per_particle_step, double strain);

// The shell command that runs one point: `EXE run CONFIG --set k=v ... -o FILE --resume` (a point
// whose run was interrupted continues from its newest checkpoint beside FILE, else starts afresh).
std::string run_command_line(const SweepPoint& p, const std::string& exe);

enum class PointState { finished, in_table, failed, missing };
const char* to_string(PointState s);

// finished: the run file holds /steady (the run ended and wrote its averages);
// in_table: no such run file here, but the sweep's table holds the point's row (it finished
// elsewhere; runners skip it like a finished point);
// failed: no /steady, and the runner left NAME.failed beside it (non-zero exit code);
// missing: neither (never run, still running, or killed).
PointState point_state(const SweepPoint& p);

// Path of the runner's failure marker for a point: output_dir/name.failed.
std::string failure_marker(const SweepPoint& p);

}  // namespace rheodem
