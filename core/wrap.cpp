#include "core/wrap.hpp"

namespace rheodem {

ContactHistory rotated(const ContactHistory& h, const PeriodicCell& cell, int k) {
  ContactHistory r = h;
  r.tangential_spring = cell.rotate(h.tangential_spring, k);
  r.rolling_spring = cell.rotate(h.rolling_spring, k);
  return r;  // torsion spring (along the normal) and maximal overlap are scalars
}

void wrap_owned(Particles& p, const PeriodicCell& cell) {
  const bool stashed = p.history_first.size() == p.n_owned + 1;
  for (std::size_t i = 0; i < p.n_owned; ++i) {
    const int k = cell.wrap(p.x[i], p.v[i], p.half_step ? &p.v_half[i] : nullptr);
    if (k == 0) continue;
    p.w[i] = cell.rotate(p.w[i], k);
    if (p.half_step) p.w_half[i] = cell.rotate(p.w_half[i], k);
    // The last forces too: the next kick uses them where a checkpoint's rebuild (resume) precedes it.
    p.ft[i].f = cell.rotate(p.ft[i].f, k);
    p.ft[i].t = cell.rotate(p.ft[i].t, k);
    if (!stashed) continue;
    for (std::uint32_t h = p.history_first[i]; h < p.history_first[i + 1]; ++h)
      p.history_store[h].history = rotated(p.history_store[h].history, cell, k);
  }
}

}  // namespace rheodem
