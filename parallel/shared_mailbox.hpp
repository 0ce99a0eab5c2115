#pragma once
// The halo's point-to-point messages through MPI-3 shared memory, when every rank of the
// communicator is on one node: each rank copies its messages into its own window and a reader
// copies them straight out of the sender's, with a counter per pair for "written" and "read".
// Open MPI's shared-memory transport takes 6-7 us for the 20-35 kB messages of SS4096 on two
// ranks of the development VM (rendezvous handshakes and a system call per message); here a
// message costs its two copies. Same contract as exchange_messages (parallel/exchange.hpp): the
// same calls in the same order on both sides of every pair, counts agreed beforehand.
//
// Lifetime: create() and the destructor are collective over the communicator (MPI_Win_allocate_
// shared and MPI_Win_free); the Halo that owns a mailbox is built and dropped on all ranks alike.
#include <mpi.h>

#include <cstdint>
#include <memory>
#include <vector>

#include "parallel/domain.hpp"
#include "parallel/exchange.hpp"
#include "parallel/spin_wait.hpp"

namespace rheodem {

class SharedMailbox {
 public:
  // Collective. nullptr when the ranks do not all share one node (or the domain is serial).
  // Each rank's window holds `capacity` doubles of outgoing messages; a call that needs more
  // sends through MPI instead (the reader learns it from the sender's header).
  static std::shared_ptr<SharedMailbox> create(const Domain& dom, std::size_t capacity);
  ~SharedMailbox();
  SharedMailbox(const SharedMailbox&) = delete;
  SharedMailbox& operator=(const SharedMailbox&) = delete;

  std::size_t capacity() const { return capacity_; }
  void exchange(const Domain& dom, const std::vector<Message>& sends, const std::vector<Message>& recvs);

 private:
  SharedMailbox() = default;
  void wait_until_at_least(std::int64_t* p, std::int64_t value);
  // Header of each rank's window, per peer r: seq[r] (messages written for r), ack[r] (messages
  // read from r), offset[r] and count[r] of the latest message for r (count -1: sent by MPI).
  std::int64_t* slot(int owner, int field, int peer) const;
  const double* data(int owner) const;
  double* my_data() const;

  MPI_Comm node_ = MPI_COMM_NULL;
  MPI_Win win_ = MPI_WIN_NULL;
  int me_ = 0, n_ = 0;
  std::size_t capacity_ = 0;
  std::vector<char*> base_;            // every rank's window, as mapped here
  std::vector<std::int64_t> sent_, received_;  // per peer: messages written / read so far
  SpinWait wait_;  // how the reader waits for a counter (parallel/spin_wait.hpp)
};

}  // namespace rheodem
