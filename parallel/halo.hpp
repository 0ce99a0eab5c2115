#pragma once
// Halo of ghost particles: every image of an owned particle that lies within `width` of some
// rank's sub-box becomes a ghost there, whatever kind of periodicity made the image (periodic
// translation, Lees-Edwards shift, wedge rotation: the Cell decides). One mechanism for all of
// them, and for one rank or many: a serial run is the same code with a single rank.
//
// Forward (every step): the owner sends the transformed position, velocity and spin of each
// image. Reverse: forces and torques that the pair kernel put on ghosts (each physical pair is
// computed once, at the lower global id) go back to the owner, rotated back into its frame, in
// a fixed order so the sum is deterministic.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <vector>

#include "core/image.hpp"
#include "core/neighbor_list.hpp"
#include "core/particles.hpp"
#include "core/threads.hpp"
#include "parallel/domain.hpp"
#include "parallel/exchange.hpp"
#include "parallel/shared_mailbox.hpp"

namespace rheodem {

class Halo {
 public:
  // Not copyable: the planned messages point into the halo's own buffers (a move keeps them).
  Halo() = default;
  Halo(const Halo&) = delete;
  Halo& operator=(const Halo&) = delete;
  Halo(Halo&&) = default;
  Halo& operator=(Halo&&) = default;

  template <class Cell>
  void build(Particles& p, const Cell& cell, const Domain& dom, double width);
  // writers: which thread refreshes each ghost (with several OpenMP threads; see GhostWriters).
  // carried_max (only where carries_every_rank()): this rank's value rides on every message of
  // the refresh, and on return holds the largest over all ranks, with no reduction of its own.
  template <class Cell>
  void update(Particles& p, const Cell& cell, const Domain& dom, const GhostWriters& writers = {},
              double* carried_max = nullptr) const;
  // Whether every rank's refresh sends to and receives from every other rank (two ranks, or a
  // few that all touch), on all ranks alike: then a value on the refresh's messages reaches everyone.
  bool carries_every_rank() const { return carries_every_rank_; }
  template <class Cell>
  void reverse_forces(Particles& p, const Cell& cell, const Domain& dom) const;

  // Keeps only the ghosts with keep[g] (0-based among the ghosts; at a rebuild: those that are
  // some listed pair's partner), here and in every sender's lists, so the refreshes and force
  // returns carry nothing that no pair reads. Returns Particles::keep_ghosts's slot map.
  std::vector<std::uint32_t> prune(Particles& p, const Domain& dom, const std::vector<std::uint8_t>& keep);

  // Adds each ghost's value to its original's (values indexed like particles: owned, ghosts).
  void reverse_add(std::vector<double>& values, const Domain& dom) const;
  // Copies each original's value to its ghosts.
  void forward_copy(std::vector<double>& values, const Domain& dom) const;

  std::size_t size() const { return n_ghosts_; }
  // Per ghost (0-based among the ghosts): the owned particle it is an image of, where that is
  // one of this rank's own; -1 for a ghost from another rank.
  std::vector<std::int64_t> ghost_sources(int rank) const {
    std::vector<std::int64_t> source(n_ghosts_, -1);
    const std::vector<Entry>& self = send_[rank];
    for (std::size_t k = 0; k < self.size(); ++k) source[recv_first_[rank] + k] = self[k].local;
    return source;
  }

 private:
  struct Entry {
    std::uint32_t local;  // owned particle on this rank
    Image image;
  };
  static constexpr int kState = 9, kForce = 6;  // doubles per ghost in refreshes and force returns
  static constexpr int kTagState = 40, kTagForce = 50;  // message tags
  static_assert(sizeof(Vec3) == 3 * sizeof(double), "ghost blocks are sent as raw Vec3 arrays");
  std::vector<std::vector<Entry>> send_;  // per destination rank, in send order
  std::vector<int> recv_first_;           // per source rank: first ghost slot (relative to n_owned)
  std::vector<int> recv_count_;           // per source rank: ghosts received
  std::size_t n_ghosts_ = 0;
  std::size_t n_remote_sent_ = 0;  // entries of send_ for other ranks
  // The messages of a refresh (state_) or a force return (force_), one per neighbour and
  // direction: planned by plan_messages() at build() and prune(), the only times their sizes
  // change, so the steps allocate nothing.
  struct Wire {
    std::vector<double> out, in;
    std::vector<std::size_t> out_first, in_first;  // per rank: first double of its block in out / in
    std::vector<Message> sends, recvs;
    std::shared_ptr<SharedMailbox> mailbox;  // all ranks on one node: the messages go through it
    void send_and_receive(const Domain& dom) const {
      if (mailbox) mailbox->exchange(dom, sends, recvs);
      else exchange_messages(dom, sends, recvs);
    }
  };
  mutable Wire state_, force_;
  bool shared_node_ = true;  // until a mailbox could not be made: the ranks span several nodes
  bool carries_every_rank_ = false;  // the refresh's messages carry one double more (carried_max)
  void plan_messages(const Domain& dom);
  template <class Cell>
  static void sort_by_image_position(std::vector<Entry>& list, const Particles& p, const Cell& cell, double cell_size);
};

// Orders a send list (and so the receiver's ghost slots) by the images' positions, in cells of
// `cell_size` along the Morton curve, as the owned particles (NeighborList::spatial_order): the
// ghosts that the same pairs read lie together, and with threads each chunk's ghosts form
// contiguous runs instead of sharing cache lines with another thread's. Stable, so the order
// depends only on the positions and the particles' order, not on the number of threads.
template <class Cell>
void Halo::sort_by_image_position(std::vector<Entry>& list, const Particles& p, const Cell& cell, double cell_size) {
  if (list.empty()) return;
  struct Keyed {
    std::uint64_t key;
    Entry entry;
  };
  // Cells counted from the list's lowest one on each axis (images lie on both sides of the box).
  std::vector<std::array<std::int64_t, 3>> c(list.size());
  std::array<std::int64_t, 3> lowest{INT64_MAX, INT64_MAX, INT64_MAX};
  for (std::size_t k = 0; k < list.size(); ++k) {
    const Vec3 y = cell.image_position(p.x[list[k].local], list[k].image);
    for (int d = 0; d < 3; ++d) {
      c[k][d] = static_cast<std::int64_t>(std::floor(y[d] / cell_size));
      lowest[d] = std::min(lowest[d], c[k][d]);
    }
  }
  std::vector<Keyed> keyed(list.size());
  for (std::size_t k = 0; k < list.size(); ++k) {
    auto u = [&](int d) { return static_cast<std::uint32_t>(c[k][d] - lowest[d]); };
    keyed[k] = {NeighborList::morton_key(u(0), u(1), u(2)), list[k]};
  }
  std::stable_sort(keyed.begin(), keyed.end(), [](const Keyed& a, const Keyed& b) { return a.key < b.key; });
  for (std::size_t k = 0; k < list.size(); ++k) list[k] = keyed[k].entry;
}

template <class Cell>
void Halo::build(Particles& p, const Cell& cell, const Domain& dom, double width) {
  p.drop_ghosts();
  const int me = dom.rank(), n_ranks = dom.size();
  send_.assign(n_ranks, {});
  const Vec3 box = cell.length();
  for (std::size_t i = 0; i < p.n_owned; ++i) {
    auto route = [&](Image im) {
      const Vec3 y = cell.image_position(p.x[i], im);
      dom.for_each_rank_near(y, width, box, [&](int r) {
        if (im.is_identity() && r == me) return;  // the particle itself
        send_[r].push_back({static_cast<std::uint32_t>(i), im});
      });
    };
    route(Image{});
    cell.for_each_image(p.x[i], width, route);
  }
  for (auto& list : send_) sort_by_image_position(list, p, cell, width);
  n_remote_sent_ = 0;
  for (int r = 0; r < n_ranks; ++r)
    if (r != me) n_remote_sent_ += send_[r].size();
  std::vector<std::vector<double>> out(n_ranks);
  for (int r = 0; r < n_ranks; ++r) {
    out[r].reserve(send_[r].size() * kParticleDoubles);
    for (const Entry& e : send_[r]) {
      const std::size_t i = e.local;
      pack_particle(p, i, cell.image_position(p.x[i], e.image), cell.image_velocity(p.v[i], e.image),
                    cell.image_spin(p.w[i], e.image), out[r]);
    }
  }
  const Received in = exchange(dom, out);
  recv_first_.assign(n_ranks, 0);
  recv_count_.assign(n_ranks, 0);
  n_ghosts_ = 0;
  for (int r = 0; r < n_ranks; ++r) {
    recv_first_[r] = static_cast<int>(n_ghosts_);
    recv_count_[r] = in.count[r] / kParticleDoubles;
    n_ghosts_ += recv_count_[r];
  }
  const std::size_t n0 = p.n_owned;
  p.resize(n0 + n_ghosts_);
  for (std::size_t g = 0; g < n_ghosts_; ++g) {
    const std::size_t a = n0 + g;
    unpack_particle(in.data.data() + g * kParticleDoubles, p, a);
    p.ft[a] = {};
  }
  plan_messages(dom);
}

template <class Cell>
void Halo::update(Particles& p, const Cell& cell, const Domain& dom, const GhostWriters& writers,
                  double* carried_max) const {
  if (carried_max && !carries_every_rank_)
    throw std::logic_error("Halo::update: a carried value needs messages between every two ranks");
  const int me = dom.rank(), n_ranks = dom.size();
  const std::size_t n0 = p.n_owned;
  // Own images: written in place, no message, each by the thread that writes that ghost.
  {
    const std::vector<Entry>& self = send_[me];
    const std::size_t first = recv_first_[me];
#pragma omp parallel
    {
      const int thread = omp_thread_id(), team = omp_team_size();
      for (std::size_t k = 0; k < self.size(); ++k) {
        if (!writers.writes(first + k, n_ghosts_, thread, team)) continue;
        const Entry& e = self[k];
        const std::size_t g = n0 + first + k;
        p.x[g] = cell.image_position(p.x[e.local], e.image);
        p.v[g] = cell.image_velocity(p.v[e.local], e.image);
        p.w[g] = cell.image_spin(p.w[e.local], e.image);
      }
    }
  }
  if (!dom.parallel()) return;
  // To each rank one message: the images' positions, velocities and spins as three blocks,
  // copied into that rank's ghost slots of p.x, p.v and p.w on arrival. One message rather than
  // three straight into the arrays: each message above the eager size costs a rendezvous, which
  // costs more than copying the blocks.
  for (int r = 0; r < n_ranks; ++r) {
    if (r == me) continue;
    const std::vector<Entry>& list = send_[r];
    const std::size_t n = list.size();
    Vec3* x = reinterpret_cast<Vec3*>(state_.out.data() + state_.out_first[r]);
    Vec3* v = x + n;
    Vec3* w = v + n;
    for (std::size_t k = 0; k < n; ++k) {
      const Entry& e = list[k];
      x[k] = cell.image_position(p.x[e.local], e.image);
      v[k] = cell.image_velocity(p.v[e.local], e.image);
      w[k] = cell.image_spin(p.w[e.local], e.image);
    }
    if (carries_every_rank_) state_.out[state_.out_first[r] + kState * n] = carried_max ? *carried_max : 0.0;
  }
  state_.send_and_receive(dom);
  for (int r = 0; r < n_ranks; ++r) {
    if (r == me) continue;
    const std::size_t a = n0 + recv_first_[r], m = recv_count_[r];
    const Vec3* x = reinterpret_cast<const Vec3*>(state_.in.data() + state_.in_first[r]);
    std::copy(x, x + m, p.x.begin() + a);
    std::copy(x + m, x + 2 * m, p.v.begin() + a);
    std::copy(x + 2 * m, x + 3 * m, p.w.begin() + a);
    if (carried_max) *carried_max = std::max(*carried_max, state_.in[state_.in_first[r] + kState * m]);
  }
}

template <class Cell>
void Halo::reverse_forces(Particles& p, const Cell& cell, const Domain& dom) const {
  const int me = dom.rank(), n_ranks = dom.size();
  const std::size_t n0 = p.n_owned;
  // The forces and torques on the ghosts from rank r go back to r as one message (two blocks,
  // see update()); what comes back for this rank's images lands in two blocks per rank, in send
  // order.
  if (dom.parallel()) {
    for (int r = 0; r < n_ranks; ++r) {
      if (r == me) continue;
      const std::size_t a = n0 + recv_first_[r], m = recv_count_[r];
      Vec3* f = reinterpret_cast<Vec3*>(force_.out.data() + force_.out_first[r]);
      for (std::size_t k = 0; k < m; ++k) {
        f[k] = p.ft[a + k].f;
        f[m + k] = p.ft[a + k].t;
      }
    }
    force_.send_and_receive(dom);
  }
  // Added in rank order, then send order: deterministic for a given decomposition. Each thread
  // adds to the owned particles of its static range (whose forces it writes elsewhere too), in
  // that order, so the sums do not depend on the number of threads.
#pragma omp parallel
  {
    const std::pair<std::size_t, std::size_t> mine = this_thread_range(n0);  // [first, second)
    for (int r = 0; r < n_ranks; ++r) {
      const std::vector<Entry>& list = send_[r];
      const std::size_t n = list.size();
      // Entry k's force and torque: this rank's own images' in their ghost slots, another
      // rank's in its message (two blocks).
      auto add = [&](const auto& entry) {
        for (std::size_t k = 0; k < n; ++k) {
          const Entry& e = list[k];
          if (e.local < mine.first || e.local >= mine.second) continue;
          const ForceTorque ft = entry(k);
          p.ft[e.local].f += cell.original_frame_vector(ft.f, e.image);
          p.ft[e.local].t += cell.original_frame_vector(ft.t, e.image);
        }
      };
      if (r == me) {
        const ForceTorque* own = p.ft.data() + n0 + recv_first_[me];
        add([own](std::size_t k) { return own[k]; });
      } else {
        const Vec3* in = reinterpret_cast<const Vec3*>(force_.in.data() + force_.in_first[r]);
        add([in, n](std::size_t k) { return ForceTorque{in[k], in[n + k]}; });
      }
    }
  }
}

}  // namespace rheodem
