#pragma once
// How a rank or a thread waits for a value that another core writes (the shared-memory halo's
// counters, parallel/shared_mailbox; a thread team's boxes and barrier, parallel/thread_team):
// spin, then yield.
//
// The partner is usually a few microseconds away (the steps differ by their imbalance), and a
// yield is a system call, which on a paravirtualised VM costs about a microsecond and delays the
// wake-up by as much: after 2 us of spinning, 2 ranks of SS4096 spent 20 % of their samples in
// sched_yield and ran at 88.5 % efficiency; spinning up to 50 us gives 90-92 %. Where ranks or
// threads outnumber the free cores (as when tests run side by side) the partner waits for this
// core, and spinning 50 us before each yield took 1.6 times as long. So each waiter keeps a running share of its waits that outlast kLongSpin (0.2 % of
// them on the 2 dedicated ranks of SS4096, 60-80 % on 4 ranks sharing 2 cores) and spins only
// kShortSpin while that share is above kMostlyShort.
#include <chrono>
#include <thread>
#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#endif

namespace rheodem {

class SpinWait {
 public:
  // Returns once ready() holds; check() runs every 64 spins (it may throw to end the wait).
  template <class Ready, class Check>
  void until(const Ready& ready, const Check& check) {
    if (ready()) return;
    using Clock = std::chrono::steady_clock;
    const Clock::time_point start = Clock::now();
    const Clock::duration spin_for = long_wait_share_ < kMostlyShort ? kLongSpin : kShortSpin;
    bool yielding = false;
    for (unsigned spins = 1; !ready(); ++spins) {
#if defined(__x86_64__) || defined(__i386__)
      _mm_pause();  // leaves a hardware-thread sibling the core (within the spread on the 2-core VM)
#endif
      if (spins % 64 == 0) {
        check();
        if (!yielding) yielding = Clock::now() - start > spin_for;
      }
      if (yielding) std::this_thread::yield();
    }
    const bool long_wait = Clock::now() - start > kLongSpin;
    long_wait_share_ += (1.0 / 32) * ((long_wait ? 1.0 : 0.0) - long_wait_share_);
  }
  template <class Ready>
  void until(const Ready& ready) {
    until(ready, [] {});
  }

 private:
  static constexpr std::chrono::microseconds kLongSpin{50}, kShortSpin{2};
  static constexpr double kMostlyShort = 1.0 / 16;
  double long_wait_share_ = 0;  // running share of the waits longer than kLongSpin
};

}  // namespace rheodem
