#include "parallel/shared_mailbox.hpp"

#include <atomic>
#include <cstring>
#include <stdexcept>
#include <string>

namespace rheodem {

namespace {

enum Field { kSeq = 0, kAck = 1, kOffset = 2, kCount = 3, kFields = 4 };

std::size_t header_bytes(int n) { return (kFields * sizeof(std::int64_t) * n + 63) / 64 * 64; }

std::int64_t load_acquire(std::int64_t* p) { return std::atomic_ref<std::int64_t>(*p).load(std::memory_order_acquire); }
void store_release(std::int64_t* p, std::int64_t v) { std::atomic_ref<std::int64_t>(*p).store(v, std::memory_order_release); }

}  // namespace

void SharedMailbox::wait_until_at_least(std::int64_t* p, std::int64_t value) {
  wait_.until([&] { return load_acquire(p) >= value; });
}

std::shared_ptr<SharedMailbox> SharedMailbox::create(const Domain& dom, std::size_t capacity) {
  if (!dom.parallel()) return nullptr;
  MPI_Comm node;
  MPI_Comm_split_type(dom.comm(), MPI_COMM_TYPE_SHARED, dom.rank(), MPI_INFO_NULL, &node);
  int node_size = 0;
  MPI_Comm_size(node, &node_size);
  int all_on_one_node = node_size == dom.size();
  MPI_Allreduce(MPI_IN_PLACE, &all_on_one_node, 1, MPI_INT, MPI_LAND, dom.comm());
  if (!all_on_one_node) {
    MPI_Comm_free(&node);
    return nullptr;
  }
  std::shared_ptr<SharedMailbox> box(new SharedMailbox());
  box->node_ = node;
  box->n_ = dom.size();
  MPI_Comm_rank(node, &box->me_);  // the key keeps the communicator's ranks
  box->capacity_ = capacity;
  const std::size_t bytes = header_bytes(box->n_) + capacity * sizeof(double);
  void* mine = nullptr;
  MPI_Win_allocate_shared(static_cast<MPI_Aint>(bytes), 1, MPI_INFO_NULL, node, &mine, &box->win_);
  std::memset(mine, 0, header_bytes(box->n_));
  box->base_.resize(box->n_);
  for (int r = 0; r < box->n_; ++r) {
    MPI_Aint size;
    int unit;
    void* at = nullptr;
    MPI_Win_shared_query(box->win_, r, &size, &unit, &at);
    box->base_[r] = static_cast<char*>(at);
  }
  box->sent_.assign(box->n_, 0);
  box->received_.assign(box->n_, 0);
  MPI_Win_lock_all(MPI_MODE_NOCHECK, box->win_);
  MPI_Barrier(node);  // every header is zeroed before anyone reads one
  return box;
}

SharedMailbox::~SharedMailbox() {
  int finalized = 0;
  MPI_Finalized(&finalized);
  if (finalized) return;
  MPI_Win_unlock_all(win_);
  MPI_Win_free(&win_);
  MPI_Comm_free(&node_);
}

std::int64_t* SharedMailbox::slot(int owner, int field, int peer) const {
  return reinterpret_cast<std::int64_t*>(base_[owner]) + field * n_ + peer;
}
const double* SharedMailbox::data(int owner) const {
  return reinterpret_cast<const double*>(base_[owner] + header_bytes(n_));
}
double* SharedMailbox::my_data() const { return reinterpret_cast<double*>(base_[me_] + header_bytes(n_)); }

void SharedMailbox::exchange(const Domain& dom, const std::vector<Message>& sends,
                             const std::vector<Message>& recvs) {
  // The window's messages are rewritten only after every reader has taken the last ones.
  for (int r = 0; r < n_; ++r)
    if (sent_[r] > 0) wait_until_at_least(slot(r, kAck, me_), sent_[r]);
  static thread_local std::vector<MPI_Request> req;
  req.clear();
  std::size_t used = 0;
  for (const Message& m : sends) {
    if (m.count == 0) continue;
    const std::size_t count = static_cast<std::size_t>(m.count);
    if (used + count <= capacity_) {
      std::memcpy(my_data() + used, m.data, count * sizeof(double));
      *slot(me_, kOffset, m.rank) = static_cast<std::int64_t>(used);
      *slot(me_, kCount, m.rank) = m.count;
      used += count;
    } else {
      *slot(me_, kCount, m.rank) = -1;
      req.emplace_back();
      MPI_Isend(m.data, m.count, MPI_DOUBLE, m.rank, m.tag, dom.comm(), &req.back());
    }
    store_release(slot(me_, kSeq, m.rank), ++sent_[m.rank]);
  }
  for (const Message& m : recvs) {
    if (m.count == 0) continue;
    const int s = m.rank;
    wait_until_at_least(slot(s, kSeq, me_), ++received_[s]);
    const std::int64_t count = *slot(s, kCount, me_);
    if (count < 0) {
      MPI_Recv(m.data, m.count, MPI_DOUBLE, s, m.tag, dom.comm(), MPI_STATUS_IGNORE);
    } else {
      if (count != m.count)
        throw std::logic_error("SharedMailbox: rank " + std::to_string(s) + " sent " + std::to_string(count) +
                               " doubles, " + std::to_string(m.count) + " expected");
      std::memcpy(m.data, data(s) + *slot(s, kOffset, me_), static_cast<std::size_t>(count) * sizeof(double));
    }
    store_release(slot(me_, kAck, s), received_[s]);
  }
  MPI_Waitall(static_cast<int>(req.size()), req.data(), MPI_STATUSES_IGNORE);
}

}  // namespace rheodem
