#pragma once
// Wall-clock seconds of work: the runs' shear and fill times, and the balances that follow
// measured times (the threads' chunks, the ranks' planes with parallel.balance_by = "time").
// A steady clock: never set back while a run measures.
#include <chrono>

namespace rheodem {

inline double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace rheodem
