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
#include <cstdint>
#include <vector>

#include "boundaries/image.hpp"
#include "core/particles.hpp"
#include "parallel/domain.hpp"
#include "parallel/exchange.hpp"

namespace rheodem {

class Halo {
 public:
  template <class Cell>
  void build(Particles& p, const Cell& cell, const Domain& dom, double width);
  template <class Cell>
  void update(Particles& p, const Cell& cell, const Domain& dom) const;
  template <class Cell>
  void reverse_forces(Particles& p, const Cell& cell, const Domain& dom) const;

  // Adds each ghost's value to its original's (values indexed like particles: owned, ghosts).
  void reverse_add(std::vector<double>& values, const Domain& dom) const;
  // Copies each original's value to its ghosts.
  void forward_copy(std::vector<double>& values, const Domain& dom) const;

  std::size_t size() const { return n_ghosts_; }

 private:
  struct Entry {
    std::uint32_t local;  // owned particle on this rank
    Image image;
  };
  static constexpr int kState = 9, kForce = 6;  // doubles per ghost in refreshes and force returns
  std::vector<std::vector<Entry>> send_;  // per destination rank, in send order
  std::vector<int> recv_first_;           // per source rank: first ghost slot (relative to n_owned)
  std::vector<int> recv_count_;           // per source rank: ghosts received
  std::size_t n_ghosts_ = 0;
};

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
    p.f[a] = {};
    p.t[a] = {};
  }
}

template <class Cell>
void Halo::update(Particles& p, const Cell& cell, const Domain& dom) const {
  const int me = dom.rank(), n_ranks = dom.size();
  const std::size_t n0 = p.n_owned;
  // Own images: written in place, no message.
  {
    const std::vector<Entry>& self = send_[me];
    const std::size_t first = n0 + recv_first_[me];
#pragma omp parallel for schedule(static)
    for (std::size_t k = 0; k < self.size(); ++k) {
      const Entry& e = self[k];
      p.x[first + k] = cell.image_position(p.x[e.local], e.image);
      p.v[first + k] = cell.image_velocity(p.v[e.local], e.image);
      p.w[first + k] = cell.image_spin(p.w[e.local], e.image);
    }
  }
  if (!dom.parallel()) return;
  std::vector<std::vector<double>> out(n_ranks);
  for (int r = 0; r < n_ranks; ++r) {
    if (r == me) continue;
    out[r].reserve(send_[r].size() * kState);
    for (const Entry& e : send_[r]) {
      const Vec3 x = cell.image_position(p.x[e.local], e.image), v = cell.image_velocity(p.v[e.local], e.image),
                 w = cell.image_spin(p.w[e.local], e.image);
      out[r].insert(out[r].end(), {x.x, x.y, x.z, v.x, v.y, v.z, w.x, w.y, w.z});
    }
  }
  std::vector<int> expect(n_ranks);
  for (int r = 0; r < n_ranks; ++r) expect[r] = r == me ? 0 : recv_count_[r] * kState;
  const Received in = exchange_known(dom, out, expect);
  for (int r = 0; r < n_ranks; ++r) {
    if (r == me) continue;
    const double* b = in.data.data() + in.offset[r];
    for (int k = 0; k < recv_count_[r]; ++k, b += kState) {
      const std::size_t a = n0 + recv_first_[r] + k;
      p.x[a] = {b[0], b[1], b[2]};
      p.v[a] = {b[3], b[4], b[5]};
      p.w[a] = {b[6], b[7], b[8]};
    }
  }
}

template <class Cell>
void Halo::reverse_forces(Particles& p, const Cell& cell, const Domain& dom) const {
  const int me = dom.rank(), n_ranks = dom.size();
  const std::size_t n0 = p.n_owned;
  std::vector<std::vector<double>> out(n_ranks);
  Received in;
  if (dom.parallel()) {
    for (int r = 0; r < n_ranks; ++r) {
      if (r == me) continue;
      for (int k = 0; k < recv_count_[r]; ++k) {
        const std::size_t a = n0 + recv_first_[r] + k;
        out[r].insert(out[r].end(), {p.f[a].x, p.f[a].y, p.f[a].z, p.t[a].x, p.t[a].y, p.t[a].z});
      }
    }
    std::vector<int> expect(n_ranks);
    for (int r = 0; r < n_ranks; ++r) expect[r] = r == me ? 0 : static_cast<int>(send_[r].size()) * kForce;
    in = exchange_known(dom, out, expect);
  }
  // Added in rank order, then send order: deterministic for a given decomposition.
  for (int r = 0; r < n_ranks; ++r) {
    const std::vector<Entry>& list = send_[r];
    for (std::size_t k = 0; k < list.size(); ++k) {
      const Entry& e = list[k];
      Vec3 f, t;
      if (r == me) {
        const std::size_t a = n0 + recv_first_[me] + k;
        f = p.f[a];
        t = p.t[a];
      } else {
        const double* b = in.data.data() + in.offset[r] + k * kForce;
        f = {b[0], b[1], b[2]};
        t = {b[3], b[4], b[5]};
      }
      p.f[e.local] += cell.original_frame_vector(f, e.image);
      p.t[e.local] += cell.original_frame_vector(t, e.image);
    }
  }
}

}  // namespace rheodem
