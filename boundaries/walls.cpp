#include "boundaries/walls.hpp"

#include <algorithm>
#include <cmath>

namespace rheodem {

void attach_to_wall(Particles& p, std::size_t i, Motion kind) {
  p.species[i] = static_cast<int>(kind);
  if (kind == Motion::free) return;
  p.inv_mass[i] = 0;
  p.inv_inertia[i] = 0;
  p.set_velocity(i, {}, {});
}

void PrescribedRotation::apply(Simulation& sim, double dt) {
  Particles& p = sim.particles();
  const double c = std::cos(omega_ * dt), s = std::sin(omega_ * dt);
  const Vec3 spin{0, 0, omega_};
  for (std::size_t i = 0; i < p.n_owned; ++i) {
    if (motion_of(p, i) != Motion::rotating) continue;
    // The drift velocity: with the predictor, controls run while v holds the prediction (equal
    // to v_half for a wall particle, whose inverse mass is zero, but v_half is what moved x).
    const Vec3 drift = p.half_step ? p.v_half[i] : p.v[i];
    const Vec3 before = p.x[i] - dt * drift;
    p.x[i] = {c * before.x - s * before.y, s * before.x + c * before.y, before.z};
    p.set_velocity(i, cross(spin, p.x[i]), spin);
  }
}

SmoothWalls::SmoothWalls(const ContactParams& contact, std::vector<CylinderWall> cylinders,
                         std::vector<SplitFloor> floors)
    : cylinders_(std::move(cylinders)), floors_(std::move(floors)),
      torque_(cylinders_.size() + 2 * floors_.size(), 0.0) {
  select_contact_law(contact, [&](auto law) {
    using Law = decltype(law);
    law_ = [prepared = typename Law::Prepared(contact)](const ContactInput& c, ContactHistory& h) {
      return Law::evaluate(c, h, prepared);
    };
  });
}

PairForce SmoothWalls::contact(double r, double m, const Vec3& x, const Vec3& v, const Vec3& w, double overlap,
                               const Vec3& n, double omega, double dt, ContactHistory& h) const {
  ContactInput c;
  c.n = n;
  c.overlap = overlap;
  c.r_i = r;
  c.r_j = 1e12 * r;  // a plane (or a cylinder much wider than the grain): a_eff = r_i
  c.m_eff = m;       // the wall's mass is infinite
  c.w_i = w;
  c.w_j = {};        // the wall's rotation enters through its surface velocity
  c.dt = dt;
  const Vec3 point = x - (r - 0.5 * overlap) * n;  // contact point, middle of the overlap
  c.v_rel = v - cross(Vec3{0, 0, omega}, point);
  return law_(c, h);
}

void SmoothWalls::add_forces(Simulation& sim) {
  Particles& p = sim.particles();
  const std::size_t nw = n_walls();
  history_.resize(p.n_owned * nw);
  std::fill(torque_.begin(), torque_.end(), 0.0);
  const double dt = sim.dt();
  for (std::size_t i = 0; i < p.n_owned; ++i) {
    if (motion_of(p, i) != Motion::free) continue;
    const Vec3 x = p.x[i];
    const double r = p.radius[i];
    auto touch = [&](std::size_t wall, std::size_t surface, double overlap, const Vec3& n, double omega) {
      ContactHistory& h = history_[i * nw + wall];
      if (overlap <= 0) {
        h = ContactHistory{};
        return;
      }
      const PairForce f = contact(r, p.mass[i], x, p.v[i], p.w[i], overlap, n, omega, dt, h);
      p.ft[i].f += f.force;
      p.ft[i].t += f.torque_i;
      torque_[surface] -= cross(x, f.force).z + f.torque_i.z;
    };
    const double rho = std::hypot(x.x, x.y);
    const Vec3 radial = rho > 0 ? Vec3{x.x / rho, x.y / rho, 0} : Vec3{1, 0, 0};
    for (std::size_t k = 0; k < cylinders_.size(); ++k) {
      const CylinderWall& c = cylinders_[k];
      const double overlap = c.grains_inside ? rho + r - c.radius : c.radius + r - rho;
      touch(k, k, overlap, c.grains_inside ? -radial : radial, c.omega);
    }
    for (std::size_t k = 0; k < floors_.size(); ++k) {
      const SplitFloor& f = floors_[k];
      const bool outer = rho > f.split_radius;
      touch(cylinders_.size() + k, cylinders_.size() + 2 * k + (outer ? 1 : 0), f.height + r - x.z, Vec3{0, 0, 1},
            outer ? f.omega_outer : f.omega_inner);
    }
  }
}

long SmoothWalls::touching() const {
  long n = 0;
  for (const ContactHistory& h : history_) n += !h.is_fresh();
  return n;
}

// Wall histories join each particle's stashed pair histories under partner id -1 - wall.
void SmoothWalls::stash_histories(Particles& p) {
  const std::size_t nw = n_walls();
  if (history_.size() != p.n_owned * nw || p.history_first.size() != p.n_owned + 1) return;
  std::vector<std::uint32_t> first(p.n_owned + 1, 0);
  std::vector<StoredHistory> store;
  store.reserve(p.history_store.size());
  for (std::size_t i = 0; i < p.n_owned; ++i) {
    store.insert(store.end(), p.history_store.begin() + p.history_first[i],
                 p.history_store.begin() + p.history_first[i + 1]);
    for (std::size_t k = 0; k < nw; ++k)
      if (!history_[i * nw + k].is_fresh())
        store.push_back({-1 - static_cast<std::int64_t>(k), history_[i * nw + k]});
    first[i + 1] = static_cast<std::uint32_t>(store.size());
  }
  p.history_first.swap(first);
  p.history_store.swap(store);
}

void SmoothWalls::restore_histories(const Particles& p) {
  const std::size_t nw = n_walls();
  history_.assign(p.n_owned * nw, ContactHistory{});
  if (p.history_first.size() != p.n_owned + 1) return;
  for (std::size_t i = 0; i < p.n_owned; ++i)
    for (std::uint32_t h = p.history_first[i]; h < p.history_first[i + 1]; ++h) {
      const std::int64_t partner = p.history_store[h].partner;
      if (partner < 0 && -1 - partner < static_cast<std::int64_t>(nw))
        history_[i * nw + static_cast<std::size_t>(-1 - partner)] = p.history_store[h].history;
    }
}

}  // namespace rheodem
