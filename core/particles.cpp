#include "core/particles.hpp"

#include <numbers>

namespace rheodem {

double sphere_mass(double radius, double density) {
  return 4.0 / 3.0 * std::numbers::pi * radius * radius * radius * density;
}

std::vector<Vec3> forces(const Particles& p) {
  std::vector<Vec3> f(p.ft.size());
  for (std::size_t i = 0; i < f.size(); ++i) f[i] = p.ft[i].f;
  return f;
}

std::vector<Vec3> torques(const Particles& p) {
  std::vector<Vec3> t(p.ft.size());
  for (std::size_t i = 0; i < t.size(); ++i) t[i] = p.ft[i].t;
  return t;
}

void set_forces_and_torques(Particles& p, const std::vector<Vec3>& f, const std::vector<Vec3>& t) {
  p.ft.resize(f.size());
  for (std::size_t i = 0; i < f.size(); ++i) p.ft[i] = {f[i], t[i]};
}

void Particles::add(std::int64_t gid, double r, double density, const Vec3& pos, const Vec3& vel,
                    const Vec3& omega, int sp) {
  const double m = sphere_mass(r, density);
  id.push_back(gid);
  species.push_back(sp);
  radius.push_back(r);
  mass.push_back(m);
  inv_mass.push_back(1.0 / m);
  inv_inertia.push_back(1.0 / (0.4 * m * r * r));
  x.push_back(pos);
  v.push_back(vel);
  w.push_back(omega);
  ft.push_back({});
  if (half_step) {
    v_half.push_back(vel);
    w_half.push_back(omega);
  }
  n_owned = size();
}

void Particles::keep_half_step(bool on) {
  half_step = on;
  v_half.assign(on ? size() : 0, {});
  w_half.assign(on ? size() : 0, {});
}

std::size_t Particles::push_copy(std::size_t s) {
  id.push_back(id[s]);
  species.push_back(species[s]);
  radius.push_back(radius[s]);
  mass.push_back(mass[s]);
  inv_mass.push_back(inv_mass[s]);
  inv_inertia.push_back(inv_inertia[s]);
  x.push_back(x[s]);
  v.push_back(v[s]);
  w.push_back(w[s]);
  ft.push_back({});
  if (half_step) {  // a ghost: unused
    v_half.push_back({});
    w_half.push_back({});
  }
  return size() - 1;
}

void Particles::resize(std::size_t n) {
  id.resize(n); species.resize(n); radius.resize(n); mass.resize(n); inv_mass.resize(n);
  inv_inertia.resize(n); x.resize(n); v.resize(n); w.resize(n); ft.resize(n);
  if (half_step) {
    v_half.resize(n);
    w_half.resize(n);
  }
}

void Particles::drop_ghosts() { resize(n_owned); }

std::vector<std::uint32_t> Particles::keep_ghosts(const std::vector<std::uint8_t>& keep) {
  std::vector<std::uint32_t> slot(keep.size(), kDropped);
  std::size_t to = n_owned;
  for (std::size_t g = 0; g < keep.size(); ++g) {
    if (!keep[g]) continue;
    const std::size_t from = n_owned + g;
    slot[g] = static_cast<std::uint32_t>(to);
    if (from != to) {
      id[to] = id[from]; species[to] = species[from]; radius[to] = radius[from]; mass[to] = mass[from];
      inv_mass[to] = inv_mass[from]; inv_inertia[to] = inv_inertia[from];
      x[to] = x[from]; v[to] = v[from]; w[to] = w[from]; ft[to] = ft[from];
    }  // (ghosts' half-step entries are unused)
    ++to;
  }
  resize(to);
  return slot;
}

namespace {
// New slot k takes old slot order[k], gathered into `spare`, which then swaps with `a`: the old
// storage becomes the spare of the next array of its type. So every array keeps storage of its
// working size (with room for the ghosts the halo appends next) and a rebuild maps and zeroes
// no fresh memory: at 262144 particles a fresh history store (60 MB) and the regrowth of the
// arrays each rebuild cost 5 % of the run, the kernel zeroing pages at their first touch.
template <class T>
void apply_order(std::vector<T>& a, const std::vector<std::uint32_t>& order, std::vector<T>& spare) {
  spare.resize(order.size());
  for (std::size_t k = 0; k < order.size(); ++k) spare[k] = a[order[k]];
  a.swap(spare);
}
}  // namespace

void Particles::permute(const std::vector<std::uint32_t>& order) {
  apply_order(id, order, spares_.ids); apply_order(species, order, spares_.ints);
  apply_order(radius, order, spares_.reals); apply_order(mass, order, spares_.reals);
  apply_order(inv_mass, order, spares_.reals); apply_order(inv_inertia, order, spares_.reals);
  apply_order(x, order, spares_.vectors); apply_order(v, order, spares_.vectors);
  apply_order(w, order, spares_.vectors); apply_order(ft, order, spares_.forces);
  if (half_step) {
    apply_order(v_half, order, spares_.vectors);
    apply_order(w_half, order, spares_.vectors);
  }
  const bool has_history = history_first.size() == n_owned + 1;
  n_owned = order.size();
  if (!has_history) return;
  std::vector<std::uint32_t>& first = spares_.first;
  std::vector<StoredHistory>& store = spares_.history;
  first.assign(order.size() + 1, 0);
  store.clear();
  reserve_with_headroom(store, history_store.size());
  for (std::size_t k = 0; k < order.size(); ++k) {
    for (std::uint32_t h = history_first[order[k]]; h < history_first[order[k] + 1]; ++h)
      store.push_back(history_store[h]);
    first[k + 1] = static_cast<std::uint32_t>(store.size());
  }
  history_first.swap(first);
  history_store.swap(store);
}

}  // namespace rheodem
