#pragma once
// Threads of one process that work like ranks: each member runs its own Simulation on its own
// sub-box with its own arrays (owned particles, ghosts, pair list), and the members meet only
// where ranks meet: the halo's messages, migration, and reductions. A Domain built on a team
// (parallel/domain.hpp) routes those through here instead of MPI. Nothing is shared line by line
// between the members' steps: a boundary particle crosses to the other core as one bulk copy per
// step, as between two ranks, and a member waits only where a rank would (docs/performance.md,
// "SS4096 against LAMMPS").
//
// Every call is collective over the team in the sense of the MPI call it stands for: the members
// make the same calls in the same order. Reductions add the members' values in member order, so
// every member gets bitwise the same result.
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "parallel/exchange.hpp"
#include "parallel/spin_wait.hpp"

namespace rheodem {

// Thrown in the members that wait on a member that left the team's calls by an exception
// (ThreadTeam::abandon): that member's exception is the one to report.
struct TeamAbandoned : std::runtime_error {
  TeamAbandoned() : std::runtime_error("another thread of the team stopped with an error") {}
};

class ThreadTeam {
 public:
  explicit ThreadTeam(int size);
  int size() const { return size_; }

  // body(me) on every member: member 0 on the calling thread, the others on threads of their
  // own; returns when all have finished. A member that throws abandons the team, so that the
  // others' waits end (TeamAbandoned); the exception of the lowest member that did not merely
  // see the team abandoned is rethrown here. The bodies must make the same collective calls: one
  // that returns early leaves the others waiting for ever. Each member is bound to its CPU of
  // cpus_to_bind(size()) while it runs, if there are any (the calling thread gets its own CPU
  // set back afterwards).
  void run(const std::function<void(int)>& body);

  // The CPUs the members of a team of `size` are bound to, member by member, or none. Bound as
  // mpirun binds ranks, so that the scheduler neither moves a member and its cache between the
  // cores nor puts two members on one core for a while: where this process may run on exactly
  // `size` CPUs (a SLURM task's cores, `taskset`, a machine with as many cores as threads), one
  // member on each, unless OMP_PROC_BIND is false. Not where more CPUs are allowed (several runs
  // side by side would otherwise all bind to the same first CPUs; the scheduler places them).
  // SS4096 on 2 members, slow state: 1.006 (0.996..1.031) times the rate unbound, 5 interleaved
  // rounds, and a narrower spread.
  static std::vector<int> cpus_to_bind(int size);
  // The rule of cpus_to_bind for the CPUs this process may run on and OMP_PROC_BIND (nullptr: unset).
  static std::vector<int> binding(const std::vector<int>& allowed, int size, const char* proc_bind);

  // v[0, n) summed (or maximised, minimised) over the members, in place, on every member.
  void sum_in_place(int me, double* v, int n);
  void sum_in_place(int me, long* v, int n);
  void sum_in_place(int me, unsigned long long* v, int n);
  void max_in_place(int me, double* v, int n);
  void max_in_place(int me, int* v, int n);
  void min_in_place(int me, int* v, int n);
  // v[0, n_sum) summed and v[n_sum, n_sum + n_max) maximised, in one call.
  void sum_and_max_in_place(int me, double* v, int n_sum, int n_max);
  // Member `root`'s s on every member.
  void broadcast(int me, std::string& s, int root);
  // Every member offers `mine`; on member 0, first(offers) runs with all offers in member order
  // while the others wait, so they may read what the others own (gathers for the output).
  template <class T, class First>
  void at_first(int me, const T* mine, const First& first) {
    posts_[me].data = mine;
    barrier(me);
    if (me == 0) {
      std::vector<const T*> offers(static_cast<std::size_t>(size_));
      for (int m = 0; m < size_; ++m) offers[m] = static_cast<const T*>(posts_[m].data);
      first(offers);
    }
    barrier(me);
  }
  // Called by a member that leaves by an exception: every member waiting in, or later entering,
  // one of the team's calls throws TeamAbandoned instead of waiting for ever.
  void abandon() { abandoned_.store(true, std::memory_order_release); }
  // As MPI_Alltoallv: send[r] goes to member r; the result holds what every member sent to `me`,
  // in member order (exchange(), parallel/exchange.hpp).
  Received alltoallv(int me, std::vector<std::vector<double>>& send);
  // Point-to-point messages (exchange_messages' contract, parallel/exchange.hpp): each sender
  // copies its messages for a peer into its box for that peer; the peer copies them out. A box
  // is rewritten only after its reader has taken the last contents.
  void messages(int me, const std::vector<Message>& sends, const std::vector<Message>& recvs);
  // Every member waits here for all the others.
  void barrier(int me);

 private:
  struct Box {  // from one member to one peer: `written` is the sender's line, `read` the reader's
    alignas(64) std::atomic<std::int64_t> written{0};  // messages written so far
    alignas(64) std::atomic<std::int64_t> read{0};     // messages taken so far
    alignas(64) std::vector<double> data;              // the latest call's messages, one after the other
    std::vector<int> count;                            // their sizes, in send order
  };
  struct alignas(64) Post {  // what a member offers the others in a collective
    const void* data = nullptr;
    std::vector<std::vector<double>>* send = nullptr;
  };
  struct alignas(64) MemberWait {  // a member's own, on a line of its own
    SpinWait wait;
  };
  // A member's values of its latest small reductions (at most kFew values of at most 8 bytes;
  // the step's reduction has up to 21, Simulation::reduce_step_sums), two calls deep: a member
  // can be at most one reduction ahead of any other (it cannot finish one before all have posted
  // to it), so the other half is never one that a member still reads.
  static constexpr int kFew = 24;
  struct alignas(64) Slot {
    std::atomic<std::int64_t> calls{0};  // small reductions posted so far
    alignas(64) unsigned char values[2][kFew * 8];
  };
  template <class T, class Op>
  void reduce(int me, T* v, int n, Op op);
  template <class Ready>
  void wait_for(int me, const Ready& ready);
  Box& box(int from, int to) { return *boxes_[static_cast<std::size_t>(from) * size_ + to]; }

  int size_;
  std::vector<std::unique_ptr<Box>> boxes_;
  std::vector<Post> posts_;
  std::vector<MemberWait> waits_;
  std::vector<Slot> slots_;
  alignas(64) std::atomic<bool> abandoned_{false};
  alignas(64) std::atomic<int> arrived_{0};
  alignas(64) std::atomic<std::int64_t> generation_{0};
};

}  // namespace rheodem
