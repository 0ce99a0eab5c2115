#pragma once
// All-to-all exchange of double buffers: send[r] goes to rank r; the result holds what every
// rank sent here, in rank order, with per-rank counts. Serial domains return send[0] as is.
// Integers travel bit-exactly through std::bit_cast.
#include <bit>
#include <cstdint>
#include <string>
#include <vector>

#include "core/particles.hpp"
#include "parallel/domain.hpp"

namespace rheodem {

struct Received {
  std::vector<double> data;
  std::vector<int> count, offset;  // per source rank, in doubles
};

Received exchange(const Domain& dom, std::vector<std::vector<double>>& send);
// The same when every rank already knows how much it receives from each rank (halo refreshes
// between rebuilds): no count exchange, only the data.
Received exchange_known(const Domain& dom, std::vector<std::vector<double>>& send, const std::vector<int>& recv_count);

// Point-to-point messages between the ranks that have something for each other, straight from
// and into the caller's arrays (halo refreshes every step: no collective over all ranks, no
// staging copies). Every receive is posted before the sends; returns when all have completed.
struct Message {
  int rank;
  double* data;
  int count;  // doubles
  int tag;
};
void exchange_messages(const Domain& dom, const std::vector<Message>& sends, const std::vector<Message>& recvs);

// Rank `root`'s s on every rank of comm. Throws std::invalid_argument (on every rank) for a string
// longer than MPI's int count.
void broadcast_string(std::string& s, int root, MPI_Comm comm);

inline double pack_int(std::int64_t v) { return std::bit_cast<double>(v); }
inline std::int64_t unpack_int(double v) { return std::bit_cast<std::int64_t>(v); }

// One particle on the wire, as ghosts and migrants both send it: id, species, radius, mass,
// inverse mass, inverse inertia, then position, velocity and spin (already mapped by the
// sender's image, for ghosts).
constexpr int kParticleDoubles = 15;

inline void pack_particle(const Particles& p, std::size_t i, const Vec3& x, const Vec3& v, const Vec3& w,
                          std::vector<double>& out) {
  out.insert(out.end(), {pack_int(p.id[i]), pack_int(p.species[i]), p.radius[i], p.mass[i], p.inv_mass[i],
                         p.inv_inertia[i], x.x, x.y, x.z, v.x, v.y, v.z, w.x, w.y, w.z});
}

inline void unpack_particle(const double* b, Particles& p, std::size_t a) {
  p.id[a] = unpack_int(b[0]);
  p.species[a] = static_cast<int>(unpack_int(b[1]));
  p.radius[a] = b[2];
  p.mass[a] = b[3];
  p.inv_mass[a] = b[4];
  p.inv_inertia[a] = b[5];
  p.x[a] = {b[6], b[7], b[8]};
  p.v[a] = {b[9], b[10], b[11]};
  p.w[a] = {b[12], b[13], b[14]};
}

}  // namespace rheodem
