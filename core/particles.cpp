#include "core/particles.hpp"

#include <numbers>

namespace rheodem {

double sphere_mass(double radius, double density) {
  return 4.0 / 3.0 * std::numbers::pi * radius * radius * radius * density;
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
  f.push_back({});
  t.push_back({});
  n_owned = size();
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
  f.push_back({});
  t.push_back({});
  return size() - 1;
}

void Particles::resize(std::size_t n) {
  id.resize(n); species.resize(n); radius.resize(n); mass.resize(n); inv_mass.resize(n);
  inv_inertia.resize(n); x.resize(n); v.resize(n); w.resize(n); f.resize(n); t.resize(n);
}

void Particles::drop_ghosts() { resize(n_owned); }

}  // namespace rheodem
