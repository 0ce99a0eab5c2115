#include "analysis/series/target_error.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace rheodem {

namespace {

double relative(const MeanError& m) {
  return m.mean != 0 ? m.error / std::abs(m.mean) : std::numeric_limits<double>::infinity();
}

bool within(double value, double target) { return target <= 0 || value <= target; }

}  // namespace

RelativeErrors relative_errors(const SteadyState& st) { return {relative(st.mu), relative(st.phi), relative(st.C)}; }

bool RelativeErrors::meet(const TargetError& t) const {
  return within(mu, t.mu) && within(phi, t.phi) && within(C, t.C);
}

double SteadyWindow::length(double end_strain) const {
  return growing ? std::max(window, end_strain - min_strain) : window;
}

bool TargetErrorStop::met(const std::vector<SystemSample>& samples) {
  if (met_ || !targets_.any() || samples.size() == checked_samples_) return met_;
  checked_samples_ = samples.size();
  const double end = samples.back().strain;
  // Not before the shortest window is complete: block averages of a few blocks underestimate
  // the error, and the steady-state test needs both halves.
  if (end - window_.min_strain < window_.window * (1 - 1e-9)) return false;
  const SteadyState st = detect_steady_state(samples, window_.min_strain, window_.length(end), window_.tolerance, d_,
                                             rho_, k_, rate_);
  met_ = st.reached && relative_errors(st).meet(targets_);
  return met_;
}

void TargetErrorStop::save(CheckpointExtras& x) const {
  x.numbers["steady.target_met"] = met_ ? 1 : 0;
  x.numbers["steady.target_checked_samples"] = static_cast<double>(checked_samples_);
}

void TargetErrorStop::load(const CheckpointExtras& x) {
  // Checkpoints written before the target-error stop existed carry no state: checked afresh.
  if (!x.numbers.count("steady.target_met")) return;
  met_ = x.number("steady.target_met") != 0;
  checked_samples_ = static_cast<std::size_t>(x.number("steady.target_checked_samples"));
}

std::string stop_reason(const TargetError& t, bool met) {
  if (!t.any()) return "strain";
  return met ? "target_error" : "strain_cap";
}

}  // namespace rheodem
