#include "parallel/exchange.hpp"

#include <limits>
#include <stdexcept>

#include "parallel/thread_team.hpp"

namespace rheodem {

namespace {

Received alltoallv(const Domain& dom, std::vector<std::vector<double>>& send, const std::vector<int>* known) {
  Received r;
  const int n = dom.size();
  r.count.assign(n, 0);
  r.offset.assign(n, 0);
  if (!dom.parallel()) {
    r.data.swap(send[0]);
    r.count[0] = static_cast<int>(r.data.size());
    return r;
  }
  if (dom.team()) return dom.team()->alltoallv(dom.rank(), send);
  std::vector<int> send_count(n), send_offset(n);
  std::vector<double> flat;
  for (int k = 0; k < n; ++k) {
    send_count[k] = static_cast<int>(send[k].size());
    send_offset[k] = static_cast<int>(flat.size());
    flat.insert(flat.end(), send[k].begin(), send[k].end());
  }
  if (known)
    r.count = *known;
  else
    MPI_Alltoall(send_count.data(), 1, MPI_INT, r.count.data(), 1, MPI_INT, dom.comm());
  int total = 0;
  for (int k = 0; k < n; ++k) { r.offset[k] = total; total += r.count[k]; }
  r.data.resize(total);
  MPI_Alltoallv(flat.data(), send_count.data(), send_offset.data(), MPI_DOUBLE, r.data.data(), r.count.data(),
                r.offset.data(), MPI_DOUBLE, dom.comm());
  return r;
}

}  // namespace

Received exchange(const Domain& dom, std::vector<std::vector<double>>& send) { return alltoallv(dom, send, nullptr); }

Received exchange_known(const Domain& dom, std::vector<std::vector<double>>& send, const std::vector<int>& recv_count) {
  return alltoallv(dom, send, &recv_count);
}

void exchange_messages(const Domain& dom, const std::vector<Message>& sends, const std::vector<Message>& recvs) {
  if (dom.team()) {
    dom.team()->messages(dom.rank(), sends, recvs);
    return;
  }
  static thread_local std::vector<MPI_Request> req;  // reused: a step's exchanges allocate nothing
  req.clear();
  req.reserve(sends.size() + recvs.size());
  for (const Message& m : recvs) {
    if (m.count == 0) continue;
    req.emplace_back();
    MPI_Irecv(m.data, m.count, MPI_DOUBLE, m.rank, m.tag, dom.comm(), &req.back());
  }
  for (const Message& m : sends) {
    if (m.count == 0) continue;
    req.emplace_back();
    MPI_Isend(m.data, m.count, MPI_DOUBLE, m.rank, m.tag, dom.comm(), &req.back());
  }
  MPI_Waitall(static_cast<int>(req.size()), req.data(), MPI_STATUSES_IGNORE);
}

void broadcast_string(std::string& s, int root, MPI_Comm comm) {
  unsigned long long n = s.size();
  MPI_Bcast(&n, 1, MPI_UNSIGNED_LONG_LONG, root, comm);
  if (n > static_cast<unsigned long long>(std::numeric_limits<int>::max()))
    throw std::invalid_argument("broadcast of a string of " + std::to_string(n) + " bytes: more than MPI's int count");
  s.resize(n);
  MPI_Bcast(s.data(), static_cast<int>(n), MPI_CHAR, root, comm);
}

}  // namespace rheodem
