#include "engine/progress.hpp"

#include <unistd.h>

#include <algorithm>
#include <cstdio>

namespace rheodem {

ProgressObserver::ProgressObserver(std::string phase, long total_steps, bool quiet)
    : phase_(std::move(phase)), total_(total_steps), tty_(isatty(fileno(stderr))), quiet_(quiet) {
  interval = 100;
  t0_ = last_print_ = std::chrono::steady_clock::now();
}

void ProgressObserver::observe(const Simulation& sim) {
  if (quiet_) return;
  const auto now = std::chrono::steady_clock::now();
  if (start_step_ < 0) {
    start_step_ = sim.step_count() - interval;
    first_seen_ = now;
    first_seen_step_ = sim.step_count();
  }
  const long done = sim.step_count() - start_step_;
  // Rate from the steps timed since the first observation (before it, the clock and the step
  // count did not start together: a restart or a phase that begins mid-run).
  const double secs = std::chrono::duration<double>(now - first_seen_).count();
  const double rate = secs > 0 ? (sim.step_count() - first_seen_step_) / secs : 0;
  const double eta = rate > 0 ? std::max(0.0, (total_ - done) / rate) : 0;
  if (tty_) {
    if (std::chrono::duration<double>(now - last_print_).count() < 0.5) return;
    std::fprintf(stderr, "\r%s: step %ld/%ld  t = %.4g  %.0f steps/s  ETA %.0f s   ", phase_.c_str(), done, total_,
                 sim.time(), rate, eta);
  } else {
    if (done < next_log_) return;
    std::fprintf(stderr, "%s: step %ld/%ld  t = %.6g  %.0f steps/s  ETA %.0f s\n", phase_.c_str(), done, total_,
                 sim.time(), rate, eta);
    next_log_ += std::max(1L, total_ / 10);
  }
  last_print_ = now;
}

void ProgressObserver::finish(const Simulation& sim) {
  if (quiet_) return;
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
  if (tty_) std::fprintf(stderr, "\n");
  std::fprintf(stderr, "%s: done at t = %.6g after %.1f s\n", phase_.c_str(), sim.time(), secs);
}

}  // namespace rheodem
