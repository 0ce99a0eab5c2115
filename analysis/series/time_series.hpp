#pragma once
// Observers of the whole system: the time series written to the run file, and the
// steady-state detector with its averages.
#include <memory>
#include <string>
#include <vector>

#include "analysis/output/checkpoint.hpp"
#include "analysis/output/run_file.hpp"
#include "analysis/series/statistics.hpp"
#include "engine/simulation.hpp"

namespace rheodem {

// One row of whole-system quantities.
struct SystemSample {
  double time = 0, strain = 0;
  Measurement m;
  double mu() const { return m.pressure != 0 ? m.tau / m.pressure : 0; }
};

// The rows a run has appended to /time_series, kept so that a restarted run, which writes a new
// output file, can write them again first. Saved in checkpoints as KEY.columns (names, one a
// line) and KEY.rows (flat).
class WrittenRows {
 public:
  // Appends `row` to the file (if any) and keeps it.
  void append(RunFile* file, const std::vector<std::pair<std::string, double>>& row);
  void save(CheckpointExtras& x, const std::string& key) const;
  // Restores the rows and appends them to `file` (if any).
  void load(const CheckpointExtras& x, const std::string& key, RunFile* file);

 private:
  std::vector<std::string> columns_;
  std::vector<double> rows_;  // every row written, flat
};

// Energy bookkeeping between samples: the work done by the boundaries (shear and box
// changes), integrated with the trapezoidal rule over the sampling interval, and the
// dissipated energy as the balance W_ext - (E_mech - E_mech(0)).
class TimeSeriesObserver : public Observer {
 public:
  TimeSeriesObserver(std::shared_ptr<RunFile> file, long every) : file_(std::move(file)) { interval = every; }
  void observe(const Simulation& sim) override;
  const std::vector<SystemSample>& samples() const { return samples_; }
  double strain_offset = 0;  // strain of preparation phases not counted as shear

  // Checkpoint/restart: samples, the rows written so far and the energy bookkeeping, under
  // keys "time_series.*".
  void save(CheckpointExtras& x) const;
  // Restores them and writes the stored rows to this observer's (new) run file.
  void load(const CheckpointExtras& x);

 private:
  std::vector<std::pair<std::string, double>> row_of(const Simulation& sim, const SystemSample& s, double dissipated) const;
  std::shared_ptr<RunFile> file_;
  std::vector<SystemSample> samples_;
  WrittenRows rows_;
  double work_ = 0, e0_ = 0, last_power_ = 0, last_time_ = 0;
  bool first_ = true;
};

struct SteadyState {
  bool reached = false;
  double window_start_strain = 0, window_end_strain = 0;
  MeanError I, p_star, mu, mu_yy, phi, C, C_no_rattlers, rattler_fraction, pressure, tau, sigma_yy;
  double onset_strain = -1;  // first strain from which a window of the same length is steady
  std::string reason;
};

// Steady state on the last `window` of strain (after at least `min_strain`): the means of the
// two halves of the window must agree within max(tolerance * |mean|, 3 standard errors) for
// p, mu and phi.
SteadyState detect_steady_state(const std::vector<SystemSample>& samples, double min_strain,
                                double window, double tolerance, double diameter, double density,
                                double stiffness, double shear_rate);

}  // namespace rheodem
