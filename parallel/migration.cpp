#include "parallel/migration.hpp"

#include "parallel/exchange.hpp"

namespace rheodem {

namespace {

// A migrant on the wire: the particle (pack_particle), force, torque, with Particles::half_step
// the half-step velocity and spin (every rank runs the same integrator, so sender and receiver
// agree), the history count, then the histories.
constexpr int kHistory = 9;  // partner id + 8 doubles

void pack(const Particles& p, std::size_t i, std::vector<double>& b) {
  pack_particle(p, i, p.x[i], p.v[i], p.w[i], b);
  b.insert(b.end(), {p.ft[i].f.x, p.ft[i].f.y, p.ft[i].f.z, p.ft[i].t.x, p.ft[i].t.y, p.ft[i].t.z});
  if (p.half_step) {
    const Vec3 &vh = p.v_half[i], &wh = p.w_half[i];
    b.insert(b.end(), {vh.x, vh.y, vh.z, wh.x, wh.y, wh.z});
  }
  const bool has = p.history_first.size() == p.n_owned + 1;
  const std::uint32_t h0 = has ? p.history_first[i] : 0, h1 = has ? p.history_first[i + 1] : 0;
  b.push_back(pack_int(h1 - h0));
  for (std::uint32_t h = h0; h < h1; ++h) {
    const StoredHistory& s = p.history_store[h];
    const ContactHistory& c = s.history;
    b.insert(b.end(), {pack_int(s.partner), c.tangential_spring.x, c.tangential_spring.y, c.tangential_spring.z,
                       c.rolling_spring.x, c.rolling_spring.y, c.rolling_spring.z, c.torsion_spring, c.max_overlap});
  }
}

// Unpacks one particle at b, appends it (and its histories) to p; returns doubles consumed.
std::size_t unpack(const double* b, Particles& p) {
  const std::size_t a = p.size();
  p.resize(a + 1);
  unpack_particle(b, p, a);
  const double* q = b + kParticleDoubles;
  p.ft[a].f = {q[0], q[1], q[2]};
  p.ft[a].t = {q[3], q[4], q[5]};
  q += 6;
  if (p.half_step) {
    p.v_half[a] = {q[0], q[1], q[2]};
    p.w_half[a] = {q[3], q[4], q[5]};
    q += 6;
  }
  const auto n_hist = unpack_int(q[0]);
  const double* h = q + 1;
  for (std::int64_t k = 0; k < n_hist; ++k, h += kHistory) {
    StoredHistory s;
    s.partner = unpack_int(h[0]);
    s.history.tangential_spring = {h[1], h[2], h[3]};
    s.history.rolling_spring = {h[4], h[5], h[6]};
    s.history.torsion_spring = h[7];
    s.history.max_overlap = h[8];
    p.history_store.push_back(s);
  }
  p.history_first.push_back(static_cast<std::uint32_t>(p.history_store.size()));
  return static_cast<std::size_t>(h - b);
}

}  // namespace

std::size_t migrate(Particles& p, const Domain& dom, const Vec3& box) {
  if (!dom.parallel()) return 0;
  const bool has_history = p.history_first.size() == p.n_owned + 1;
  std::vector<std::vector<double>> out(dom.size());
  std::vector<std::uint32_t> stay;
  for (std::size_t i = 0; i < p.n_owned; ++i) {
    const int r = dom.owner_of(p.x[i], box);
    if (r == dom.rank())
      stay.push_back(static_cast<std::uint32_t>(i));
    else
      pack(p, i, out[r]);
  }
  const std::size_t left = p.n_owned - stay.size();
  const Received in = exchange(dom, out);
  if (!has_history) {  // keep the CSR consistent so arrivals can append theirs
    p.history_first.assign(p.n_owned + 1, 0);
    p.history_store.clear();
  }
  p.permute(stay);  // drops the leavers, keeps the order of the rest
  for (std::size_t k = 0; k < in.data.size();) k += unpack(in.data.data() + k, p);
  p.n_owned = p.size();
  return left;
}

void keep_owned(Particles& p, const Domain& dom, const Vec3& box) {
  if (!dom.parallel()) return;
  std::vector<std::uint32_t> mine;
  for (std::size_t i = 0; i < p.n_owned; ++i)
    if (dom.owner_of(p.x[i], box) == dom.rank()) mine.push_back(static_cast<std::uint32_t>(i));
  p.permute(mine);
}

}  // namespace rheodem
