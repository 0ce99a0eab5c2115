#pragma once
// Progress of long work: on a terminal a live line (step, simulated time, steps/s, ETA); in a
// log file one line every 10% of the run.
#include <chrono>
#include <string>

#include "engine/simulation.hpp"

namespace rheodem {

class ProgressObserver : public Observer {
 public:
  ProgressObserver(std::string phase, long total_steps, bool quiet);
  void observe(const Simulation& sim) override;
  void finish(const Simulation& sim) override;
  bool wants_stress() const override { return false; }  // reads the step count and the clock only

 private:
  std::string phase_;
  long total_, start_step_ = -1, next_log_ = 0;
  bool tty_, quiet_;
  std::chrono::steady_clock::time_point t0_, last_print_;
  std::chrono::steady_clock::time_point first_seen_;  // the rate is measured from the first observation
  long first_seen_step_ = 0;
};

}  // namespace rheodem
