#include "parallel/thread_team.hpp"

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <stdexcept>
#include <string>
#include <thread>

#include "core/threads.hpp"

#if defined(__linux__)
#include <pthread.h>
#include <sched.h>
#endif

namespace rheodem {

// Waits as the ranks' halo reader does (parallel/spin_wait.hpp); a member that abandoned the
// team ends every wait.
template <class Ready>
void ThreadTeam::wait_for(int me, const Ready& ready) {
  waits_[me].wait.until(ready, [&] {
    if (abandoned_.load(std::memory_order_acquire)) throw TeamAbandoned();
  });
}

ThreadTeam::ThreadTeam(int size)
    : size_(size), posts_(static_cast<std::size_t>(size)), waits_(static_cast<std::size_t>(size)),
      slots_(static_cast<std::size_t>(size)) {
  if (size < 1) throw std::invalid_argument("ThreadTeam: size " + std::to_string(size) + " (at least 1)");
  boxes_.resize(static_cast<std::size_t>(size) * size);
  for (auto& b : boxes_) b = std::make_unique<Box>();
}

namespace {
// OMP_PROC_BIND=false as the OpenMP runtime reads it: any case, blanks around it allowed.
bool is_false(const char* value) {
  std::string v;
  for (const char* c = value; *c; ++c)
    if (!std::isspace(static_cast<unsigned char>(*c))) v += static_cast<char>(std::tolower(static_cast<unsigned char>(*c)));
  return v == "false";
}
}  // namespace

std::vector<int> ThreadTeam::binding(const std::vector<int>& allowed, int size, const char* proc_bind) {
  if (size < 2 || static_cast<int>(allowed.size()) != size) return {};
  if (proc_bind && is_false(proc_bind)) return {};
  return allowed;
}

namespace {

#if defined(__linux__)
void bind_this_thread(int cpu) {
  cpu_set_t one;
  CPU_ZERO(&one);
  CPU_SET(cpu, &one);
  pthread_setaffinity_np(pthread_self(), sizeof(one), &one);  // a refusal leaves it unbound
}
#endif

}  // namespace

// Off Linux allowed_cpus() is empty, and nothing is bound.
std::vector<int> ThreadTeam::cpus_to_bind(int size) {
  return binding(allowed_cpus(), size, std::getenv("OMP_PROC_BIND"));
}

void ThreadTeam::run(const std::function<void(int)>& body) {
  std::vector<std::exception_ptr> errors(static_cast<std::size_t>(size_));
  const std::vector<int> cpus = cpus_to_bind(size_);
#if defined(__linux__)
  cpu_set_t callers;  // the calling thread's own, given back after the run
  const bool restore = !cpus.empty() && pthread_getaffinity_np(pthread_self(), sizeof(callers), &callers) == 0;
#endif
  auto member = [&](int me) {
#if defined(__linux__)
    if (!cpus.empty()) bind_this_thread(cpus[me]);
#endif
    try {
      body(me);
    } catch (...) {
      errors[me] = std::current_exception();
      abandon();
    }
  };
  std::vector<std::thread> others;
  for (int me = 1; me < size_; ++me) others.emplace_back(member, me);
  member(0);
  for (std::thread& t : others) t.join();
#if defined(__linux__)
  if (restore) pthread_setaffinity_np(pthread_self(), sizeof(callers), &callers);
#endif
  for (const std::exception_ptr& e : errors) {
    if (!e) continue;
    try {
      std::rethrow_exception(e);
    } catch (const TeamAbandoned&) {
      continue;  // the cause is another member's exception
    }
  }
}

// A counter of arrivals and a generation number: the last to arrive starts the next generation,
// the others wait for it.
void ThreadTeam::barrier(int me) {
  if (size_ == 1) return;
  const std::int64_t generation = generation_.load(std::memory_order_acquire);
  if (arrived_.fetch_add(1, std::memory_order_acq_rel) == size_ - 1) {
    arrived_.store(0, std::memory_order_relaxed);
    generation_.store(generation + 1, std::memory_order_release);
    return;
  }
  wait_for(me, [&] { return generation_.load(std::memory_order_acquire) != generation; });
}

// A few values (such as the step's one reduction, Simulation::reduce_step_sums): each member
// posts them in its slot and counts the post; every member waits for each other's count and
// combines the values in member order. One wait per member and reduction, against two barriers.
// More values: each member posts its array, and after a barrier every member combines all of
// them in member order; a second barrier keeps the arrays alive until everyone has read them.
template <class T, class Op>
void ThreadTeam::reduce(int me, T* v, int n, Op op) {
  static_assert(sizeof(T) <= 8, "a slot holds values of at most 8 bytes");
  if (size_ == 1) return;
  if (n <= kFew) {
    Slot& mine = slots_[me];
    const std::int64_t call = mine.calls.load(std::memory_order_relaxed) + 1;
    std::memcpy(mine.values[call & 1], v, static_cast<std::size_t>(n) * sizeof(T));
    mine.calls.store(call, std::memory_order_release);
    T result[kFew], x[kFew];
    for (int m = 0; m < size_; ++m) {
      const Slot& s = slots_[m];
      if (m != me) wait_for(me, [&] { return s.calls.load(std::memory_order_acquire) >= call; });
      std::memcpy(x, s.values[call & 1], static_cast<std::size_t>(n) * sizeof(T));
      for (int k = 0; k < n; ++k) result[k] = m == 0 ? x[k] : op(k, result[k], x[k]);
    }
    std::copy(result, result + n, v);
    return;
  }
  std::vector<T> result(static_cast<std::size_t>(n));
  posts_[me].data = v;
  barrier(me);
  for (int k = 0; k < n; ++k) result[k] = static_cast<const T*>(posts_[0].data)[k];
  for (int m = 1; m < size_; ++m)
    for (int k = 0; k < n; ++k) result[k] = op(k, result[k], static_cast<const T*>(posts_[m].data)[k]);
  barrier(me);
  std::copy(result.begin(), result.end(), v);
}

void ThreadTeam::sum_in_place(int me, double* v, int n) { reduce(me, v, n, [](int, double a, double b) { return a + b; }); }
void ThreadTeam::sum_in_place(int me, long* v, int n) { reduce(me, v, n, [](int, long a, long b) { return a + b; }); }
void ThreadTeam::sum_in_place(int me, unsigned long long* v, int n) {
  reduce(me, v, n, [](int, unsigned long long a, unsigned long long b) { return a + b; });
}
void ThreadTeam::max_in_place(int me, double* v, int n) {
  reduce(me, v, n, [](int, double a, double b) { return std::max(a, b); });
}
void ThreadTeam::max_in_place(int me, int* v, int n) {
  reduce(me, v, n, [](int, int a, int b) { return std::max(a, b); });
}
void ThreadTeam::min_in_place(int me, int* v, int n) {
  reduce(me, v, n, [](int, int a, int b) { return std::min(a, b); });
}
void ThreadTeam::sum_and_max_in_place(int me, double* v, int n_sum, int n_max) {
  reduce(me, v, n_sum + n_max, [n_sum](int k, double a, double b) { return k < n_sum ? a + b : std::max(a, b); });
}

void ThreadTeam::broadcast(int me, std::string& s, int root) {
  if (size_ == 1) return;
  posts_[me].data = &s;
  barrier(me);
  std::string copy = *static_cast<const std::string*>(posts_[root].data);
  barrier(me);
  s = std::move(copy);
}

Received ThreadTeam::alltoallv(int me, std::vector<std::vector<double>>& send) {
  Received r;
  r.count.assign(size_, 0);
  r.offset.assign(size_, 0);
  posts_[me].send = &send;
  barrier(me);
  int total = 0;
  for (int m = 0; m < size_; ++m) {
    r.offset[m] = total;
    r.count[m] = static_cast<int>((*posts_[m].send)[me].size());
    total += r.count[m];
  }
  r.data.resize(static_cast<std::size_t>(total));
  for (int m = 0; m < size_; ++m) {
    const std::vector<double>& in = (*posts_[m].send)[me];
    std::copy(in.begin(), in.end(), r.data.begin() + r.offset[m]);
  }
  barrier(me);
  return r;
}

void ThreadTeam::messages(int me, const std::vector<Message>& sends, const std::vector<Message>& recvs) {
  // Per peer, this call's messages in send order; a box is rewritten once its reader has taken
  // what the last call put there.
  for (int peer = 0; peer < size_; ++peer) {
    if (peer == me) continue;
    Box& b = box(me, peer);
    const std::int64_t written = b.written.load(std::memory_order_relaxed);
    bool any = false;
    for (const Message& m : sends) any |= m.rank == peer && m.count > 0;
    if (!any) continue;
    wait_for(me, [&] { return b.read.load(std::memory_order_acquire) == written; });
    b.data.clear();
    b.count.clear();
    for (const Message& m : sends) {
      if (m.rank != peer || m.count == 0) continue;
      b.data.insert(b.data.end(), m.data, m.data + m.count);
      b.count.push_back(m.count);
    }
    b.written.store(written + 1, std::memory_order_release);
  }
  for (int peer = 0; peer < size_; ++peer) {
    if (peer == me) continue;
    bool any = false;
    for (const Message& m : recvs) any |= m.rank == peer && m.count > 0;
    if (!any) continue;
    Box& b = box(peer, me);
    const std::int64_t taken = b.read.load(std::memory_order_relaxed);
    wait_for(me, [&] { return b.written.load(std::memory_order_acquire) > taken; });
    std::size_t at = 0, k = 0;
    for (const Message& m : recvs) {
      if (m.rank != peer || m.count == 0) continue;
      if (k >= b.count.size() || b.count[k] != m.count)
        throw std::logic_error("ThreadTeam: member " + std::to_string(peer) + " sent message " + std::to_string(k) +
                               " of another size than member " + std::to_string(me) + " expects (" +
                               std::to_string(m.count) + " doubles)");
      std::memcpy(m.data, b.data.data() + at, static_cast<std::size_t>(m.count) * sizeof(double));
      at += static_cast<std::size_t>(m.count);
      ++k;
    }
    b.read.store(taken + 1, std::memory_order_release);
  }
}

}  // namespace rheodem
