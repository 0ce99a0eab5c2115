#pragma once
// Wall-clock seconds of work: the runs' shear and fill times, and the balances that follow
// measured times (the threads' chunks, the ranks' planes with parallel.balance_by = "time").
// A steady clock: never set back while a run measures.
#include <chrono>

namespace rheodem {

using WorkClock = std::chrono::steady_clock;

inline double seconds_since(WorkClock::time_point t0) {
  return std::chrono::duration<double>(WorkClock::now() - t0).count();
}

}  // namespace rheodem
