#pragma once
// The target-error stop (steady.target_error): after steady.min_strain, a run goes on until the
// block-averaged standard errors of mu, phi and C over its steady window, relative to their
// means, meet every target, or until run.strain (then an upper bound) is reached. With targets
// the steady window grows from steady.min_strain to the current strain (a fixed-length window
// would never shrink the errors); steady.window_strain is the shortest window checked, so that
// the block averages have enough blocks before they are trusted.
#include <string>
#include <vector>

#include "analysis/output/checkpoint.hpp"
#include "analysis/series/time_series.hpp"

namespace rheodem {

// steady.target_error: relative standard errors of mu, phi, C at which a run may stop before
// run.strain (analysis/series/target_error.hpp); 0 means "no target for this quantity".
struct TargetError {
  double mu = 0, phi = 0, C = 0;
  bool any() const { return mu > 0 || phi > 0 || C > 0; }
};


// The relative standard errors a steady state reached, and whether they meet `t`.
struct RelativeErrors {
  double mu = 0, phi = 0, C = 0;
  bool meet(const TargetError& t) const;
};
RelativeErrors relative_errors(const SteadyState& st);

// What the steady averages of a run with targets are taken over: the window from min_strain to
// the last sample (at least `min_window`); without targets the last `window` of strain.
struct SteadyWindow {
  double min_strain = 0, window = 0;
  double tolerance = 0.02;  // steady.tolerance of the halves test
  bool growing = false;     // true with targets
  double length(double end_strain) const;
};

// Decides the stop at each new time-series sample. Deterministic in the samples, so a restart
// (which restores the samples) reaches the same decision at the same step.
class TargetErrorStop {
 public:
  TargetErrorStop(TargetError targets, SteadyWindow window, double diameter, double density, double stiffness,
                  double shear_rate)
      : targets_(targets), window_(window), d_(diameter), rho_(density), k_(stiffness), rate_(shear_rate) {}
  // True once the targets are met; checks only when `samples` has grown since the last call.
  bool met(const std::vector<SystemSample>& samples);
  bool met() const { return met_; }
  const TargetError& targets() const { return targets_; }
  // Checkpoint state under "steady.target_*".
  void save(CheckpointExtras& x) const;
  void load(const CheckpointExtras& x);

 private:
  TargetError targets_;
  SteadyWindow window_;
  double d_, rho_, k_, rate_;
  std::size_t checked_samples_ = 0;
  bool met_ = false;
};

// "target_error" (stopped early on the targets), "strain_cap" (targets given, run.strain reached
// first) or "strain" (no targets: the run ran its fixed strain).
std::string stop_reason(const TargetError& t, bool met);

}  // namespace rheodem
