#include "engine/simulation.hpp"

#include <algorithm>
#include <numbers>
#include <stdexcept>

#include "core/threads.hpp"
#include "core/work_clock.hpp"
#include "core/wrap.hpp"
#include "contact/contact_law.hpp"
#include "parallel/migration.hpp"

namespace rheodem {

namespace {

// The elastic energy of the listed contacts, and (links) the contacts as Simulation::contact_links
// lists them, from the same pass over the pairs. Threads take whole blocks of kThreadGrain owned
// particles; the energy is summed per block and the blocks' sums in block order, the links joined
// in block order: the same bits and the same list for any number of threads.
using Link = std::pair<std::uint32_t, std::uint32_t>;

// The elastic energy of the pairs of owned particles [i0, i1); their contacts appended to links.
template <class Law>
double elastic_energy_of(const Particles& p, const NeighborList& nl, const ContactParams& cp, std::size_t i0,
                         std::size_t i1, std::vector<Link>& links) {
  double e = 0;
  for (std::size_t i = i0; i < i1; ++i)
    for (std::uint32_t k = nl.first(i); k < nl.first(i + 1); ++k) {
      const std::uint32_t j = nl.partner(k);
      const Vec3 rij = p.x[i] - p.x[j];
      const double d2 = norm2(rij), rsum = p.radius[i] + p.radius[j];
      if (d2 < rsum * rsum) links.emplace_back(static_cast<std::uint32_t>(i), j);  // as contact_links()
      const double dist = std::sqrt(d2);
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

template <class Law>
double sum_elastic_energy(const Particles& p, const NeighborList& nl, const ContactParams& cp,
                          std::vector<Link>& links) {
  const std::size_t n_blocks = (p.n_owned + kThreadGrain - 1) / kThreadGrain;
  const int n_threads = std::max(1, std::min(omp_threads(), static_cast<int>(n_blocks)));
  std::vector<double> block_energy(n_blocks, 0.0);
  std::vector<std::vector<Link>> range_links(n_threads);
#pragma omp parallel num_threads(n_threads)
  {
    const int t = omp_thread_id(), team = omp_team_size();
    for (int r = t; r < n_threads; r += team) {
      const std::size_t b0 = n_blocks * r / n_threads, b1 = n_blocks * (r + 1) / n_threads;
      std::vector<Link>& mine = range_links[r];
      for (std::size_t b = b0; b < b1; ++b)
        block_energy[b] = elastic_energy_of<Law>(p, nl, cp, b * kThreadGrain,
                                                 std::min(p.n_owned, (b + 1) * kThreadGrain), mine);
    }
  }
  links.clear();
  for (const auto& r : range_links) links.insert(links.end(), r.begin(), r.end());
  double e = 0;
  for (double b : block_energy) e += b;
  return e;
}

}  // namespace

Simulation::Simulation(Particles particles, PeriodicCell cell, ContactParams contact, double dt, double skin,
                       Domain domain, Handed handed)
    : p_(std::move(particles)), cell_(cell), contact_(contact), nl_(skin), domain_(domain), dt_(dt) {
  wrap_owned(p_, cell_);
  if (handed == Handed::whole_scene) keep_owned(p_, domain_, cell_.length());
  select_contact_law(contact_, [&](auto law) {
    using Law = decltype(law);
    kernel_ = ContactForceKernel<Law>{};
    nl_.keep_rest_history(Law::has_rest_history);
    elastic_energy_ = &sum_elastic_energy<Law>;
  });
  double r_max = 0;
  for (double r : p_.radius) r_max = std::max(r_max, r);
  r_max = domain_.max(r_max);
  halo_width_ = 2.0 * r_max + skin;
  for (int d = 0; d < 3; ++d)
    if (cell_.periodic(d) && cell_.length()[d] < 2.0 * halo_width_)
      throw std::invalid_argument("box length " + std::to_string(cell_.length()[d]) + " along " +
                                  "xyz"[d] + " is smaller than twice the interaction range plus skin (" +
                                  std::to_string(2.0 * halo_width_) + "): enlarge the box or use fewer, smaller particles");
}

std::string Simulation::kernel_description() const { return pair_kernel_description(contact_, buffer_.isa); }

// The region the pair list covers: this rank's sub-box plus the halo; along open
// (non-periodic) directions also whatever the particles reach beyond the box.
Vec3 Simulation::domain_lo() const {
  Vec3 lo = domain_.lo(cell_.length());
  for (int d = 0; d < 3; ++d) {
    if (!cell_.periodic(d))
      for (std::size_t a = 0; a < p_.size(); ++a) lo[d] = std::min(lo[d], p_.x[a][d]);
    lo[d] -= halo_width_;
  }
  return lo;
}

Vec3 Simulation::domain_hi() const {
  Vec3 hi = domain_.hi(cell_.length());
  for (int d = 0; d < 3; ++d) {
    if (!cell_.periodic(d))
      for (std::size_t a = 0; a < p_.size(); ++a) hi[d] = std::max(hi[d], p_.x[a][d]);
    hi[d] += halo_width_;
  }
  return hi;
}

void Simulation::rebuild() {
  kinetic_sums_valid_ = false;  // the particles may change ranks and order
  // Before the first build the histories (if any) come from a checkpoint, already stashed.
  if (nl_.n_rebuilds() > 0) nl_.stash_histories(p_);
  for (auto& c : contributions_) c->stash_histories(p_);
  p_.drop_ghosts();
  wrap_owned(p_, cell_);  // in a wedge: rotates spins and the stashed histories too
  domain_.balance(p_.x, p_.n_owned, cell_.length(), halo_width_, balance_weight());
  migrate(p_, domain_, cell_.length());
  p_.permute(NeighborList::spatial_order(p_, domain_.lo(cell_.length()), domain_.hi(cell_.length()), halo_width_));
  cell_.start_halo_build();
  cell_at_build_ = cell_;
  halo_.build(p_, cell_, domain_, halo_width_);
  nl_.build(p_, domain_lo(), domain_hi());
  // Ghosts that no listed pair reads (the pair is another rank's, or the image only reaches the
  // halo's outer part) leave the halo: about half of them, which the refreshes and force returns
  // then do not carry.
  nl_.renumber_ghost_partners(p_.n_owned, halo_.prune(p_, domain_, nl_.ghosts_in_pairs(p_.n_owned, p_.n_ghost())));
  nl_.restore_histories(p_);
  for (auto& c : contributions_) c->restore_histories(p_);
  incidence_built_ = false;  // built when a step keeps its pair forces
  // The threads' plan now, not at the first force evaluation: the halo refresh before it
  // already uses it (which thread refreshes each ghost: the owner of its source).
  if (omp_threads() > 1) buffer_.chunks.plan(nl_, p_.size(), omp_threads(), halo_.ghost_sources(domain_.rank()));
}

// Every rank rebuilds at the same step, so all of them have a measurement or none has. The
// median step of the interval: a step in which the core was taken away (another process, an
// interrupt) does not count, while a slower core or a denser region slows every step. The
// estimate then follows each interval half way.
double Simulation::balance_weight() {
  if (!domain_.balances_by_time()) return 1.0;
  if (!step_work_.empty() && p_.n_owned > 0) {
    auto mid = step_work_.begin() + static_cast<std::ptrdiff_t>(step_work_.size() / 2);
    std::nth_element(step_work_.begin(), mid, step_work_.end());
    const double measured = work_scale_ * *mid / static_cast<double>(p_.n_owned);
    work_per_particle_step_ = work_per_particle_step_ > 0 ? 0.5 * (work_per_particle_step_ + measured) : measured;
  }
  step_work_.clear();
  return work_per_particle_step_ > 0 ? work_per_particle_step_ : 1.0;
}

void Simulation::record_step_work() {
  if (domain_.balances_by_time()) {
    // A list that is not rebuilt for a long time (a resting packing) keeps the newest steps.
    if (step_work_.size() >= 4096) step_work_.erase(step_work_.begin(), step_work_.begin() + 2048);
    step_work_.push_back(work_seconds_);
  }
  work_seconds_ = 0;
}

// Could a pair that is not listed have come into contact since the build? Relative to the mean
// flow's map M (PeriodicCell::affine_deformation_since), two particles (or a particle and an image)
// at separation r_b at the build are now at (I + M) r_b + (their non-affine displacements), of
// length >= (1 - |M|) |r_b| - 2 max|non-affine|. An unlisted pair had |r_b| >= R + skin, with R
// = r_i + r_j <= 2 r_max, so it cannot touch while 2 max|non-affine| + |M| (2 r_max + skin) stays
// below the skin (|M|: the Frobenius norm, >= the spectral norm). Testing the absolute
// displacement instead would count the streaming velocity gamma_dot L_y / 2 of the particles
// near the sheared faces and the offset drift: a rebuild every ~200 steps in SS4096, and more
// often the larger the box, where neighbours only move apart at gamma_dot (r_i + r_j).
// Every rank takes the same decision: `displacement` is the largest over all ranks.
bool Simulation::pair_list_outdated(double displacement) const {
  const Mat3 M = cell_.affine_deformation_since(cell_at_build_);
  double m2 = 0;
  for (const auto& row : M.m)
    for (double v : row) m2 += v * v;
  const double affine_reach = std::sqrt(m2) * halo_width_ + cell_.image_drift_beyond_affine(cell_at_build_);
  return 2.0 * displacement + affine_reach > nl_.skin();
}

// The ranks meet at the halo refresh anyway. Where every rank's refresh reaches every other
// (Halo::carries_every_rank: two ranks, or two thread domains), the rebuild test's largest
// displacement rides on it, and the step meets the others twice (the refresh, the force return)
// instead of three times; when the list is outdated (every ~100 steps) that refresh is wasted, and
// the rebuilt halo is refreshed again. Elsewhere the displacement came with the step's reduction,
// before the controls (reduce_step_sums); a control's remap since scales every particle's
// non-affine displacement by at most remap_growth_ (remap_length). The same decisions either way
// but for that bound.
void Simulation::refresh_halo_or_rebuild() {
  const GhostWriters& writers = buffer_.chunks.ghost_refreshers;
  if (displacement_in_refresh()) {
    double displacement = max_nonaffine_displacement();
    halo_.update(p_, cell_, domain_, writers, &displacement);
    if (!pair_list_outdated(displacement)) return;
  } else if (!pair_list_outdated(remap_growth_ * step_displacement_)) {
    halo_.update(p_, cell_, domain_, writers);
    return;
  }
  rebuild();
  halo_.update(p_, cell_, domain_, writers);
}

double Simulation::max_nonaffine_displacement() const {
  return nl_.max_nonaffine_displacement(p_, cell_.affine_deformation_since(cell_at_build_));
}

// The step's one reduction, where there were three: the kick pass's kinetic sums (when a control
// reads the stress every step), the last force evaluation's contact sums when no observer has
// needed them summed since (contact_sums_pending_), and the rebuild test's largest non-affine
// displacement unless the halo refresh carries it (refresh_halo_or_rebuild). The same additions
// in the same order as reductions of their own: bitwise the same sums.
void Simulation::reduce_step_sums() {
  const bool kinetic = kinetic_blocks_current_, contacts = contact_sums_pending_;
  const bool displacement = !displacement_in_refresh();
  if (!kinetic && !contacts && !displacement) return;
  double s[21];
  int n = 0;
  if (kinetic) {
    std::fill(s, s + 10, 0.0);
    for (const KineticBlock& b : kinetic_blocks_) {
      s[0] += b.mass;
      for (int a = 0; a < 3; ++a) s[1 + a] += b.momentum[a];
      for (int a = 0; a < 6; ++a) s[4 + a] += b.moment[a];
    }
    n = 10;
  }
  if (contacts) {
    pack_contact_sums(s + n);
    n += 10;
  }
  if (displacement) s[n] = max_nonaffine_displacement();
  domain_.sum_and_max_in_place(s, n, displacement ? 1 : 0);
  if (kinetic) std::copy(s, s + 10, kinetic_sums_);
  kinetic_blocks_current_ = false;
  kinetic_sums_valid_ = kinetic;
  if (contacts) unpack_contact_sums(s + n - 10);
  if (displacement) step_displacement_ = s[n];
  remap_growth_ = 1;
}

// This rank's contact virial and count as 10 doubles (the count exact: far below 2^53), and the
// sums over ranks back from them.
void Simulation::pack_contact_sums(double* s) const {
  std::copy(&local_virial_.m[0][0], &local_virial_.m[0][0] + 9, s);
  s[9] = static_cast<double>(local_contacts_);
}

void Simulation::unpack_contact_sums(const double* s) {
  std::copy(s, s + 9, &last_virial_.m[0][0]);
  last_contacts_ = static_cast<long>(s[9]);
  contact_sums_pending_ = false;
}

// The contact sums of the last force evaluation over ranks, now (an observer reads them).
void Simulation::settle_contact_sums() {
  if (!contact_sums_pending_) return;
  double s[10];
  pack_contact_sums(s);
  domain_.sum_in_place(s, 10);
  unpack_contact_sums(s);
}

void Simulation::require_contact_sums(const char* who) const {
  if (contact_sums_pending_)
    throw std::logic_error(std::string("Simulation::") + who +
                           ": the last forces' contact sums are not summed over ranks yet (read them in observe())");
}

void Simulation::compute_forces(bool want_sums, bool owned_forces_reset, bool defer_sums) {
  // Owned and ghost ranges apart, each particle reset by the thread that writes it in the pair
  // loop and the integrator (the owned split, OwnedSplit; GhostWriters), so the lines stay in its cache.
  // The ghosts' records for the 8-lane kernel too (if it reads them); the kernel fills the owned ones.
  const std::size_t n_owned = owned_forces_reset ? 0 : p_.n_owned, n_ghosts = p_.size() - p_.n_owned;
  const bool fill_records = buffer_.records_wanted;
  if (fill_records) buffer_.records.resize(p_.size());
  const WorkClock::time_point work_start = WorkClock::now();  // the local work, for the time balance
#pragma omp parallel
  {
    const auto [i0, i1] = this_thread_range(n_owned);
    for (std::size_t i = i0; i < i1; ++i) {
      p_.ft[i] = {p_.mass[i] * gravity_, {}};
    }
    // Each ghost by the thread that writes it in the pair loop (GhostWriters).
    const int thread = omp_thread_id(), team = omp_team_size();
    for (std::size_t g = 0; g < n_ghosts; ++g)
      if (buffer_.chunks.ghost_writers.writes(g, n_ghosts, thread, team)) {
        p_.ft[p_.n_owned + g] = {};
        if (fill_records) buffer_.records.fill(p_, p_.n_owned + g, p_.n_owned + g + 1);
      }
  }
  buffer_.records_filled = fill_records;
  sums_.wanted = want_sums;
  // step_ + 1: the step this evaluation completes (initialise() evaluates step 0's forces).
  const long completes = initialised_ ? step_ + 1 : step_;
  buffer_.keep = pair_forces_wanted(completes);
  if (buffer_.keep && !incidence_built_) {
    nl_.build_incidence(p_.size());
    incidence_built_ = true;
  }
  kernel_(p_, nl_, contact_, dt_, sums_, buffer_);
  pair_forces_step_ = buffer_.keep ? completes : -1;
  work_seconds_ += seconds_since(work_start);
  halo_.reverse_forces(p_, cell_, domain_);
  for (auto& c : contributions_) c->add_forces(*this);
  if (want_sums) {
    local_virial_ = sums_.total_virial();
    local_contacts_ = sums_.total_contacts();
    contact_sums_pending_ = true;
    if (!defer_sums) settle_contact_sums();
  }
}

// The kick-and-drift pass (body(i) per owned particle). When a control reads the stress every
// step (kinetic_wanted_), the pass also sums, per block, what the kinetic stress needs from the
// velocities and positions it leaves (the half-step ones: v_half with the predictor, else v):
// the controls read it before anything moves them again, and a pass over all the particles by
// one thread (measure_stress(), 9 % of a stress-controlled run) is saved.
template <class Body, class Wide>
void Simulation::kick_pass(const Body& body, const Wide& wide) {
  kinetic_sums_valid_ = false;
  if (!kinetic_wanted_) {
    for_each_block_in_thread_ranges(p_.n_owned, [&](std::size_t i0, std::size_t i1) {
      for (std::size_t i = wide(i0, i1); i < i1; ++i) body(i);
    });
    return;
  }
  kinetic_blocks_.resize((p_.n_owned + kThreadGrain - 1) / kThreadGrain);
  const Vec3* vel = predict_ ? p_.v_half.data() : p_.v.data();
  for_each_block_in_thread_ranges(p_.n_owned, [&](std::size_t i0, std::size_t i1) {
    for (std::size_t i = wide(i0, i1); i < i1; ++i) body(i);
    KineticBlock s;
    for (std::size_t i = i0; i < i1; ++i) {
      if (!is_grain(i)) continue;
      const double m = p_.mass[i];
      Vec3 u = vel[i];
      u.x -= streaming_rate_ * p_.x[i].y;
      const Vec3 mu = m * u;
      s.mass += m;
      s.momentum[0] += mu.x; s.momentum[1] += mu.y; s.momentum[2] += mu.z;
      s.moment[0] += mu.x * u.x; s.moment[1] += mu.y * u.y; s.moment[2] += mu.z * u.z;
      s.moment[3] += mu.x * u.y; s.moment[4] += mu.x * u.z; s.moment[5] += mu.y * u.z;
    }
    kinetic_blocks_[i0 / kThreadGrain] = s;
  });
  kinetic_blocks_current_ = true;
}

bool Simulation::controls_need_stress() const {
  for (const auto& c : controls_)
    if (c->needs_stress_every_step()) return true;
  return false;
}

// The blocks in order, then over ranks; K = sum m u u - (sum m u)(sum m u) / sum m, the
// fluctuations about the grains' mean velocity as measure_stress() takes them.
Mat3 Simulation::stress_tensor() const {
  if (!kinetic_sums_valid_) return measure_stress().stress;
  require_contact_sums("stress_tensor");
  const double* s = kinetic_sums_;
  const double inv_mass = s[0] > 0 ? 1.0 / s[0] : 0.0;
  const double* P = s + 1;
  const double* S = s + 4;
  const int at[3][3] = {{0, 3, 4}, {3, 1, 5}, {4, 5, 2}};
  const double inv_V = 1.0 / cell_.volume();
  Mat3 stress;
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b)
      stress.m[a][b] = (S[at[a][b]] - P[a] * P[b] * inv_mass + last_virial_.m[a][b]) * inv_V;
  return stress;
}

// The integrator's loops split the owned particles by this_thread_range, as the pair loop's
// chunks and the force return do. The kicks that end a step first claim the lines of v and w
// that other threads may have read since (for_each_in_thread_ranges; observers read them all).
// The kick and drift that starts a step does not: since the pair loop's records of another
// thread's particles come packed by that thread (ThreadChunks::exports), no other thread has
// read its x, v, w at every step (docs/contributing.md, "Threads and cache lines").
void Simulation::kick(double h) {
  kinetic_sums_valid_ = false;
  for_each_in_thread_ranges(p_.n_owned, [&](std::size_t i) {
    p_.v[i] += (h * p_.inv_mass[i]) * p_.ft[i].f;
    p_.w[i] += (h * p_.inv_inertia[i]) * p_.ft[i].t;
  }, p_.v, p_.w);
}

// The first half kick and the drift in one pass over the particles (same arithmetic as a
// kick followed by a drift).
void Simulation::kick_and_drift(double h, double dt) {
  kick_pass([&](std::size_t i) {
    p_.v[i] += (h * p_.inv_mass[i]) * p_.ft[i].f;
    p_.w[i] += (h * p_.inv_inertia[i]) * p_.ft[i].t;
    p_.x[i] += dt * p_.v[i];
  });
}

// With the predictor, the first half kick, the drift and the prediction for this step's dashpots
// in one pass: v(t + dt/2) = v(t) + dt/2 f(t)/m goes to v_half (and moves x), and v takes the
// prediction v(t + dt/2) + dt/2 f(t)/m. f(t) is not needed after this, so the same pass resets
// the owned forces for the new evaluation (gravity, no torque). The ghosts' slots of v and w are
// stale until the halo refresh. `deferred`: v(t) is v_half + dt/2 f(t)/m, the last step's final
// half kick, which was left to this pass; the same operations as the final kick and then this
// pass, so bitwise the same, with one pass over the particles instead of two (or three: the
// prediction used to be a pass of its own, after the rebuild; now the rebuild carries v_half).
// Claims: x, v and w are read by other threads in the pair loop and the halo; v_half, w_half
// and the forces only by this thread since it last wrote them.
template <bool deferred>
void Simulation::kick_drift_and_predict(double h, double dt) {
  kick_pass([&](std::size_t i) {
    const Vec3 dv = (h * p_.inv_mass[i]) * p_.ft[i].f, dw = (h * p_.inv_inertia[i]) * p_.ft[i].t;
    const Vec3 v_half = deferred ? (p_.v_half[i] + dv) + dv : p_.v[i] + dv;
    const Vec3 w_half = deferred ? (p_.w_half[i] + dw) + dw : p_.w[i] + dw;
    p_.v_half[i] = v_half;
    p_.w_half[i] = w_half;
    p_.x[i] += dt * v_half;
    p_.v[i] = v_half + dv;
    p_.w[i] = w_half + dw;
    p_.ft[i] = {p_.mass[i] * gravity_, {}};
  }, [&](std::size_t i0, std::size_t i1) {  // the same, 8 particles at a time (AVX-512)
    return wide_integrator_ ? kick_drift_and_predict_8<deferred>(p_, i0, i1, h, dt, gravity_) : i0;
  });
  velocities_predicted_ = true;
}

// The second half kick, from the kept v(t + dt/2) with the new forces (the prediction is
// discarded; bitwise the same as restoring v(t + dt/2) and kicking).
void Simulation::kick_from_half_step(double h) {
  kinetic_sums_valid_ = false;
  for_each_in_thread_ranges(p_.n_owned, [&](std::size_t i) {
    p_.v[i] = p_.v_half[i] + (h * p_.inv_mass[i]) * p_.ft[i].f;
    p_.w[i] = p_.w_half[i] + (h * p_.inv_inertia[i]) * p_.ft[i].t;
  }, p_.v, p_.w);
  velocities_predicted_ = false;
}

bool Simulation::sums_wanted_next_step() const {
  if (controls_need_stress()) return true;
  for (const auto& o : observers_)
    if (o->wants_stress() && (step_ + 1) % o->interval == 0) return true;
  return false;
}

bool Simulation::pair_forces_wanted(long step) const {
  for (const auto& o : observers_)
    if (o->wants_pair_forces() && (step == 0 || step % o->interval == 0)) return true;
  return false;
}

std::vector<Simulation::ContactRecord> Simulation::recorded_contacts() const {
  if (pair_forces_step_ != step_ || buffer_.force.size() != nl_.n_pairs())
    throw std::logic_error("Simulation::recorded_contacts: the pair forces of step " + std::to_string(step_) +
                           " were not kept (an observer must return true from wants_pair_forces())");
  std::vector<ContactRecord> out;
  for (std::size_t i = 0; i < p_.n_owned; ++i)
    for (std::uint32_t k = nl_.first(i); k < nl_.first(i + 1); ++k) {
      if (!nl_.is_touching(k)) continue;
      const std::uint32_t j = nl_.partner(k);
      out.push_back({static_cast<std::uint32_t>(i), j, p_.x[i] - p_.x[j], buffer_.force[k].force});
    }
  return out;
}

void Simulation::set_velocity_predictor(bool on) {
  if (on != predict_ && (final_kick_pending_ || velocities_predicted_))
    throw std::logic_error("Simulation::set_velocity_predictor inside run(): switch the scheme between runs");
  predict_ = on;
}

void Simulation::initialise() {
  if (initialised_) return;
  rebuild();
  compute_forces(true);
  initialised_ = true;
}

void Simulation::step() { advance(false); }

// The final half kick: v(t + dt) from v(t + dt/2) (p_.v_half with the predictor) and f(t + dt).
void Simulation::final_kick(double h) {
  if (predict_) kick_from_half_step(h);
  else kick(h);
}

// The deferred final kick of the last step and this step's first kick and drift use the same
// forces f(t); the same operations in the same order as final_kick() then kick_and_drift(), so
// bitwise the same, with one pass over the particles instead of two.
void Simulation::final_kick_then_kick_and_drift(double h, double dt) {
  kick_pass([&](std::size_t i) {
    const Vec3 dv = (h * p_.inv_mass[i]) * p_.ft[i].f, dw = (h * p_.inv_inertia[i]) * p_.ft[i].t;
    p_.v[i] = (p_.v[i] + dv) + dv;
    p_.w[i] = (p_.w[i] + dw) + dw;
    p_.x[i] += dt * p_.v[i];
  });
}

bool Simulation::observers_observe(long step) const {
  for (const auto& o : observers_)
    if (step % o->interval == 0) return true;
  return false;
}

bool Simulation::observers_read_particles() const {
  for (const auto& o : observers_)
    if (step_ % o->interval == 0 && o->reads_particles(step_)) return true;
  return false;
}

void Simulation::advance(bool may_defer) {
  initialise();
  // After set_velocity_predictor (never while a final kick is pending): size or drop v_half.
  if (p_.half_step != predict_) p_.keep_half_step(predict_);
  const WorkClock::time_point kick_start = WorkClock::now();
  kinetic_wanted_ = controls_need_stress();
  if (predict_) {
    if (final_kick_pending_) kick_drift_and_predict<true>(0.5 * dt_, dt_);
    else kick_drift_and_predict<false>(0.5 * dt_, dt_);
  } else {
    if (final_kick_pending_) final_kick_then_kick_and_drift(0.5 * dt_, dt_);
    else kick_and_drift(0.5 * dt_, dt_);
  }
  final_kick_pending_ = false;
  work_seconds_ += seconds_since(kick_start);
  cell_.advance(dt_);
  reduce_step_sums();
  for (auto& c : controls_) c->apply(*this, dt_);
  refresh_halo_or_rebuild();
  // The contact sums wait for the next step's reduction unless an observer reads them now.
  compute_forces(sums_wanted_next_step(), /*owned_forces_reset=*/predict_, may_defer && !observers_observe(step_ + 1));
  record_step_work();
  time_ += dt_;
  ++step_;
  if (may_defer && !observers_read_particles()) final_kick_pending_ = true;
  else final_kick(0.5 * dt_);
  for (auto& o : observers_)
    if (step_ % o->interval == 0) o->observe(*this);
}

void Simulation::resume(const ResumeState& now) {
  if (initialised_) throw std::logic_error("Simulation::resume after the run has started");
  rebuild();
  std::vector<std::pair<std::int64_t, std::size_t>> slot(now.id.size());
  for (std::size_t k = 0; k < now.id.size(); ++k) slot[k] = {now.id[k], k};
  std::sort(slot.begin(), slot.end());
  for (std::size_t i = 0; i < p_.n_owned; ++i) {
    auto it = std::lower_bound(slot.begin(), slot.end(), std::pair{p_.id[i], std::size_t{0}});
    if (it == slot.end() || it->first != p_.id[i])
      throw std::invalid_argument("resume: no current position for particle id " + std::to_string(p_.id[i]));
    p_.x[i] = now.position[it->second];
  }
  kinetic_sums_valid_ = false;
  cell_ = now.cell;
  time_ = now.time;
  step_ = now.step;
  last_virial_ = now.last_virial;
  last_contacts_ = now.last_contacts;
  contact_sums_pending_ = false;
  initialised_ = true;
}

void Simulation::run(long n_steps, const std::function<bool()>& stop) {
  initialise();
  for (long s = 0; s < n_steps; ++s) {
    advance(/*may_defer=*/s + 1 < n_steps);
    if (stop && stop()) break;
  }
  if (final_kick_pending_) {
    final_kick(0.5 * dt_);
    final_kick_pending_ = false;
  }
  settle_contact_sums();  // a stop between steps leaves them pending
  for (auto& o : observers_) o->finish(*this);
}

void Simulation::remap_length(int d, double L) {
  // Images reach one box length: a box thinner than two halo widths would need second images.
  if (cell_.periodic(d) && L < 2.0 * halo_width_)
    throw std::runtime_error("box length along " + std::string(1, "xyz"[d]) + " shrank to " + std::to_string(L) +
                             ", below twice the interaction range plus skin (" + std::to_string(2.0 * halo_width_) +
                             "), at step " + std::to_string(step_) + ": the box is too thin for its largest particles;"
                             " use more particles or a less anisotropic start");
  const double scale = L / cell_.length()[d];
  const double rate = d == 1 ? streaming_rate_ : 0.0;
  kinetic_sums_valid_ = false;
  // x and its image at the build's (I + M) x_b both scale along d, so each particle's non-affine
  // displacement u becomes A u, of length at most max(1, scale) |u| (refresh_halo_or_rebuild).
  remap_growth_ *= std::max(1.0, scale);
  // Each thread its own particles (as the integrator's passes), so that the lines stay put.
  auto remap = [&](std::size_t i) {
    const double old = p_.x[i][d];
    p_.x[i][d] = old * scale;
    const double dv = rate * (p_.x[i][d] - old);
    p_.v[i].x += dv;
    if (p_.half_step) p_.v_half[i].x += dv;
  };
  if (p_.half_step) for_each_in_thread_ranges(p_.n_owned, remap, p_.x, p_.v, p_.v_half);
  else for_each_in_thread_ranges(p_.n_owned, remap, p_.x, p_.v);
  cell_.set_length(d, L);
}

// Contacts as (owned i, any j) pairs of local indices; the pair list holds each once.
std::vector<std::pair<std::uint32_t, std::uint32_t>> Simulation::contact_links() const {
  std::vector<std::pair<std::uint32_t, std::uint32_t>> links;
  for (std::size_t i = 0; i < p_.n_owned; ++i)
    for (std::uint32_t k = nl_.first(i); k < nl_.first(i + 1); ++k) {
      const std::uint32_t j = nl_.partner(k);
      const double rs = p_.radius[i] + p_.radius[j];
      if (norm2(p_.x[i] - p_.x[j]) < rs * rs) links.emplace_back(static_cast<std::uint32_t>(i), j);
    }
  return links;
}

std::vector<double> Simulation::count_contacts(const std::vector<std::pair<std::uint32_t, std::uint32_t>>& links,
                                               const std::vector<double>& excluded) const {
  std::vector<double> z(p_.size(), 0.0);
  for (auto [a, b] : links)
    if (excluded.empty() || (!excluded[a] && !excluded[b])) { z[a] += 1; z[b] += 1; }
  halo_.reverse_add(z, domain_);  // a contact with an image counts for the original
  z.resize(p_.n_owned);
  return z;
}

std::vector<int> Simulation::contact_numbers() const {
  const std::vector<double> z = count_contacts(contact_links(), {});
  return {z.begin(), z.end()};
}

Measurement Simulation::measure() const {
  Measurement m = measure_stress();
  std::vector<std::pair<std::uint32_t, std::uint32_t>> links;
  m.elastic_energy = domain_.sum(elastic_energy_(p_, nl_, contact_, links));
  // Rattlers: repeatedly drop grains with fewer than 4 contacts and their contacts. Flags
  // travel to the ghosts so every rank sees the same network. Wall particles are supports, never
  // rattlers, and are not counted: their contacts with grains count for the grains.
  std::vector<double> rattler(p_.size(), 0.0);
  std::vector<double> z = count_contacts(links, {});
  for (;;) {
    long changed = 0;
    for (std::size_t i = 0; i < p_.n_owned; ++i)
      if (is_grain(i) && !rattler[i] && z[i] < 4) { rattler[i] = 1; ++changed; }
    if (domain_.sum(changed) == 0) break;
    halo_.forward_copy(rattler, domain_);
    z = count_contacts(links, rattler);
  }
  long n_rattlers = 0, n_grains = 0;
  double z_sum = 0;
  for (std::size_t i = 0; i < p_.n_owned; ++i) {
    if (!is_grain(i)) continue;
    ++n_grains;
    if (rattler[i]) ++n_rattlers; else z_sum += z[i];
  }
  const long n_all = domain_.sum(n_grains);
  n_rattlers = domain_.sum(n_rattlers);
  z_sum = domain_.sum(z_sum);
  const long n_load = n_all - n_rattlers;
  m.coordination_no_rattlers = n_load > 0 ? z_sum / n_load : 0;
  m.rattler_fraction = n_all ? double(n_rattlers) / n_all : 0;
  return m;
}

Measurement Simulation::measure_stress() const {
  Measurement m;
  require_contact_sums("measure_stress");
  const double V = cell_.volume();
  // Only the grains (species 0, integrated) enter the kinetic stress, the energies, the mean
  // velocity and the solid volume. Wall particles (boundaries/walls.hpp: fixed or rotating) move
  // as prescribed, with zero inverse mass and inertia: their motion is the boundary's, not part
  // of the grains' fluctuation energy (and 1 / inv_inertia would be infinite).
  // Between the predictor's pass and the final half kick the integrator's velocities are the
  // half-step ones (the stress control reads them there), not the dashpots' predictions.
  const std::vector<Vec3>& vel = velocities_predicted_ ? p_.v_half : p_.v;
  const std::vector<Vec3>& spin = velocities_predicted_ ? p_.w_half : p_.w;
  Vec3 mean_v;
  double mass = 0;
  for (std::size_t i = 0; i < p_.n_owned; ++i) {
    if (!is_grain(i)) continue;
    Vec3 v = vel[i];
    v.x -= streaming_rate_ * p_.x[i].y;
    mean_v += p_.mass[i] * v;
    mass += p_.mass[i];
  }
  {
    double buf[4] = {mean_v.x, mean_v.y, mean_v.z, mass};
    domain_.sum_in_place(buf, 4);
    mean_v = {buf[0], buf[1], buf[2]};
    mass = buf[3];
  }
  if (mass > 0) mean_v *= 1.0 / mass;
  double solid = 0;
  for (std::size_t i = 0; i < p_.n_owned; ++i) {
    if (!is_grain(i)) continue;
    Vec3 v = vel[i];
    v.x -= streaming_rate_ * p_.x[i].y;
    v -= mean_v;
    add_outer(m.kinetic_stress, v, v, p_.mass[i]);
    m.kinetic_energy += 0.5 * p_.mass[i] * norm2(v);
    m.rotational_energy += 0.5 / p_.inv_inertia[i] * norm2(spin[i]);
    m.potential_energy -= p_.mass[i] * dot(gravity_, p_.x[i]);
    const double r = p_.radius[i];
    solid += 4.0 / 3.0 * std::numbers::pi * r * r * r;
  }
  {
    double buf[13];
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) buf[3 * a + b] = m.kinetic_stress.m[a][b];
    buf[9] = m.kinetic_energy; buf[10] = m.rotational_energy; buf[11] = m.potential_energy; buf[12] = solid;
    domain_.sum_in_place(buf, 13);
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) m.kinetic_stress.m[a][b] = buf[3 * a + b];
    m.kinetic_energy = buf[9]; m.rotational_energy = buf[10]; m.potential_energy = buf[11]; solid = buf[12];
  }
  const long n_all = domain_.sum(static_cast<long>(p_.n_owned));
  m.contact_stress = last_virial_;
  m.kinetic_stress *= 1.0 / V;
  m.contact_stress *= 1.0 / V;
  m.stress = m.kinetic_stress;
  m.stress += m.contact_stress;
  m.pressure = m.stress.trace() / 3.0;
  m.tau = -m.stress.m[0][1];
  m.contacts = last_contacts_;
  m.coordination = n_all ? 2.0 * last_contacts_ / n_all : 0;
  m.volume_fraction = solid / V;
  return m;
}

}  // namespace rheodem
