#include "core/simulation.hpp"

#include <algorithm>
#include <numbers>
#include <stdexcept>

#include "contact/contact_law.hpp"

namespace rheodem {

namespace {

template <class Law>
double sum_elastic_energy(const Particles& p, const NeighborList& nl, const ContactParams& cp) {
  double e = 0;
  for (std::size_t i = 0; i < p.n_owned; ++i)
    for (std::uint32_t k = nl.first(i); k < nl.first(i + 1); ++k) {
      const std::uint32_t j = nl.partner(k);
      const Vec3 rij = p.x[i] - p.x[j];
      const double dist = norm(rij), rsum = p.radius[i] + p.radius[j];
      if (dist >= rsum) continue;
      ContactInput c;
      c.n = (1.0 / dist) * rij;
      c.overlap = rsum - dist;
      c.r_i = p.radius[i];
      c.r_j = p.radius[j];
      e += Law::elastic_energy(c, nl.history(k), cp);
    }
  return e;
}

}  // namespace

Simulation::Simulation(Particles particles, PeriodicCell cell, ContactParams contact, double dt, double skin)
    : p_(std::move(particles)), cell_(cell), contact_(contact), nl_(skin), dt_(dt) {
  select_contact_law(contact_, [&](auto law) {
    using Law = decltype(law);
    kernel_ = ContactForceKernel<Law>{};
    elastic_energy_ = &sum_elastic_energy<Law>;
  });
  double r_max = 0;
  for (double r : p_.radius) r_max = std::max(r_max, r);
  halo_width_ = 2.0 * r_max + skin;
  for (int d = 0; d < 3; ++d)
    if (cell_.periodic(d) && cell_.length()[d] < 2.0 * halo_width_)
      throw std::invalid_argument("box length " + std::to_string(cell_.length()[d]) + " along " +
                                  "xyz"[d] + " is smaller than twice the interaction range plus skin (" +
                                  std::to_string(2.0 * halo_width_) + "): enlarge the box or use fewer, smaller particles");
}

Vec3 Simulation::domain_lo() const {
  Vec3 lo;
  for (int d = 0; d < 3; ++d) {
    if (cell_.periodic(d)) { lo[d] = -halo_width_; continue; }
    double m = 0;
    for (std::size_t a = 0; a < p_.size(); ++a) m = std::min(m, p_.x[a][d]);
    lo[d] = m - halo_width_;
  }
  return lo;
}

Vec3 Simulation::domain_hi() const {
  Vec3 hi;
  for (int d = 0; d < 3; ++d) {
    if (cell_.periodic(d)) { hi[d] = cell_.length()[d] + halo_width_; continue; }
    double m = cell_.length()[d];
    for (std::size_t a = 0; a < p_.size(); ++a) m = std::max(m, p_.x[a][d]);
    hi[d] = m + halo_width_;
  }
  return hi;
}

void Simulation::rebuild() {
  nl_.stash_histories(p_);
  p_.drop_ghosts();
  for (std::size_t i = 0; i < p_.n_owned; ++i) cell_.wrap(p_.x[i], p_.v[i]);
  p_.permute(NeighborList::spatial_order(p_, cell_.length(), halo_width_));
  cell_.start_halo_build();
  halo_.build(p_, cell_, halo_width_);
  nl_.build(p_, domain_lo(), domain_hi());
  nl_.restore_histories(p_);
  if (omp_threads() > 1) nl_.build_incidence(p_.size());
}

void Simulation::compute_forces(bool want_sums) {
  const std::size_t n = p_.size();
#pragma omp parallel for schedule(static)
  for (std::size_t a = 0; a < n; ++a) {
    p_.f[a] = a < p_.n_owned ? p_.mass[a] * gravity_ : Vec3{};
    p_.t[a] = {};
  }
  sums_.wanted = want_sums;
  kernel_(p_, nl_, contact_, dt_, sums_, buffer_);
  halo_.reverse_forces(p_, cell_);
  if (want_sums) {
    Mat3 v;
    long c = 0;
    for (std::size_t i = 0; i < p_.n_owned; ++i) { v += sums_.virial[i]; c += sums_.contacts[i]; }
    last_virial_ = v;
    last_contacts_ = c;
  }
}

void Simulation::kick(double h) {
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < p_.n_owned; ++i) {
    p_.v[i] += (h * p_.inv_mass[i]) * p_.f[i];
    p_.w[i] += (h * p_.inv_inertia[i]) * p_.t[i];
  }
}

void Simulation::predict_velocities() {
  const double h = 0.5 * dt_;
  v_half_.assign(p_.v.begin(), p_.v.begin() + p_.n_owned);
  w_half_.assign(p_.w.begin(), p_.w.begin() + p_.n_owned);
  kick(h);
}

void Simulation::restore_half_step_velocities() {
  std::copy(v_half_.begin(), v_half_.end(), p_.v.begin());
  std::copy(w_half_.begin(), w_half_.end(), p_.w.begin());
}

void Simulation::drift(double dt) {
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < p_.n_owned; ++i) p_.x[i] += dt * p_.v[i];
}

bool Simulation::sums_wanted_next_step() const {
  for (const auto& c : controls_)
    if (c->needs_stress_every_step()) return true;
  for (const auto& o : observers_)
    if ((step_ + 1) % o->interval == 0) return true;
  return false;
}

void Simulation::initialise() {
  if (initialised_) return;
  rebuild();
  compute_forces(true);
  initialised_ = true;
}

void Simulation::step() {
  initialise();
  kick(0.5 * dt_);
  drift(dt_);
  cell_.advance(dt_);
  for (auto& c : controls_) c->apply(*this, dt_);
  if (nl_.needs_rebuild(p_, cell_.image_drift())) rebuild();
  if (predict_) predict_velocities();
  halo_.update(p_, cell_);
  compute_forces(sums_wanted_next_step());
  if (predict_) restore_half_step_velocities();
  kick(0.5 * dt_);
  time_ += dt_;
  ++step_;
  for (auto& o : observers_)
    if (step_ % o->interval == 0) o->observe(*this);
}

void Simulation::run(long n_steps, const std::function<bool()>& stop) {
  initialise();
  for (long s = 0; s < n_steps; ++s) {
    step();
    if (stop && stop()) break;
  }
  for (auto& o : observers_) o->finish(*this);
}

void Simulation::remap_length(int d, double L) {
  const double scale = L / cell_.length()[d];
  const double rate = d == 1 ? streaming_rate_ : 0.0;
  for (std::size_t i = 0; i < p_.n_owned; ++i) {
    const double old = p_.x[i][d];
    p_.x[i][d] = old * scale;
    p_.v[i].x += rate * (p_.x[i][d] - old);
  }
  cell_.set_length(d, L);
}

namespace {

// Owned-particle index of particle a (owned, or a ghost whose original is owned here).
std::size_t original_of(std::size_t a, const Particles& p, const Halo& halo) {
  return a < p.n_owned ? a : halo.source(a - p.n_owned);
}

}  // namespace

std::vector<int> Simulation::contact_numbers() const {
  std::vector<int> z(p_.n_owned, 0);
  for (std::size_t i = 0; i < p_.n_owned; ++i)
    for (std::uint32_t k = nl_.first(i); k < nl_.first(i + 1); ++k) {
      const std::uint32_t j = nl_.partner(k);
      const double rs = p_.radius[i] + p_.radius[j];
      if (norm2(p_.x[i] - p_.x[j]) >= rs * rs) continue;
      ++z[i];
      ++z[original_of(j, p_, halo_)];
    }
  return z;
}

Measurement Simulation::measure() const {
  Measurement m = measure_stress();
  m.elastic_energy = elastic_energy_(p_, nl_, contact_);
  // Rattlers: repeatedly drop particles with fewer than 4 contacts and their contacts.
  std::vector<std::pair<std::uint32_t, std::uint32_t>> links;
  for (std::size_t i = 0; i < p_.n_owned; ++i)
    for (std::uint32_t k = nl_.first(i); k < nl_.first(i + 1); ++k) {
      const std::uint32_t j = nl_.partner(k);
      const double rs = p_.radius[i] + p_.radius[j];
      if (norm2(p_.x[i] - p_.x[j]) < rs * rs)
        links.emplace_back(static_cast<std::uint32_t>(i), static_cast<std::uint32_t>(original_of(j, p_, halo_)));
    }
  std::vector<int> z(p_.n_owned, 0);
  for (auto [a, b] : links) { ++z[a]; ++z[b]; }
  std::vector<char> rattler(p_.n_owned, 0);
  for (bool changed = true; changed;) {
    changed = false;
    for (std::size_t i = 0; i < p_.n_owned; ++i)
      if (!rattler[i] && z[i] < 4) { rattler[i] = 1; changed = true; }
    if (!changed) break;
    std::fill(z.begin(), z.end(), 0);
    for (auto [a, b] : links)
      if (!rattler[a] && !rattler[b]) { ++z[a]; ++z[b]; }
  }
  long n_rattlers = 0, z_sum = 0;
  for (std::size_t i = 0; i < p_.n_owned; ++i) {
    if (rattler[i]) ++n_rattlers; else z_sum += z[i];
  }
  const long n_load = static_cast<long>(p_.n_owned) - n_rattlers;
  m.coordination_no_rattlers = n_load > 0 ? double(z_sum) / n_load : 0;
  m.rattler_fraction = p_.n_owned ? double(n_rattlers) / p_.n_owned : 0;
  return m;
}

Measurement Simulation::measure_stress() const {
  Measurement m;
  const double V = cell_.volume();
  // Velocity fluctuations about the shear profile, with their mean removed (Galilean invariant).
  Vec3 mean_v;
  double mass = 0;
  for (std::size_t i = 0; i < p_.n_owned; ++i) {
    Vec3 v = p_.v[i];
    v.x -= streaming_rate_ * p_.x[i].y;
    mean_v += p_.mass[i] * v;
    mass += p_.mass[i];
  }
  if (mass > 0) mean_v *= 1.0 / mass;
  double solid = 0;
  for (std::size_t i = 0; i < p_.n_owned; ++i) {
    Vec3 v = p_.v[i];
    v.x -= streaming_rate_ * p_.x[i].y;
    v -= mean_v;
    add_outer(m.kinetic_stress, v, v, p_.mass[i]);
    m.kinetic_energy += 0.5 * p_.mass[i] * norm2(v);
    m.rotational_energy += 0.5 / p_.inv_inertia[i] * norm2(p_.w[i]);
    m.potential_energy -= p_.mass[i] * dot(gravity_, p_.x[i]);
    const double r = p_.radius[i];
    solid += 4.0 / 3.0 * std::numbers::pi * r * r * r;
  }
  m.contact_stress = last_virial_;
  m.kinetic_stress *= 1.0 / V;
  m.contact_stress *= 1.0 / V;
  m.stress = m.kinetic_stress;
  m.stress += m.contact_stress;
  m.pressure = m.stress.trace() / 3.0;
  m.tau = -m.stress.m[0][1];
  m.contacts = last_contacts_;
  m.coordination = p_.n_owned ? 2.0 * last_contacts_ / p_.n_owned : 0;
  m.volume_fraction = solid / V;
  return m;
}

}  // namespace rheodem
