#pragma once
// Energy budget of a sheared run, with the dissipation measured independently of the energy
// change (issue 8, hard cases): an observer that, after every step, re-evaluates each contact
// from the contact law's parts with exactly the inputs the force kernel used, and sums
//   - the shear work   V (-sigma_yx) gamma_dot dt   (sigma_yx = sum y_ij f_x / V + kinetic part:
//     the component conjugate to the streaming velocity v_x = gamma_dot y; it differs from
//     sigma_xy, which tau = -sigma_xy uses, by the spin torque, zero on average),
//   - the box work     sum_d sum_ij r_ij,d (k delta n_ij)_d dL_d / L_d  (energy the system gives
//     to a box that stress control enlarges: its remap moves positions affinely and keeps the
//     velocity fluctuations, so no kinetic term; and it moves them without a velocity, so the
//     dashpots and the tangential springs, which see velocities only, take no part: only the
//     normal springs' virial works, not the full contact stress),
//   - the dissipation  normal and tangential dashpots gamma v^2 dt, the Coulomb slider
//     (spring energy released by the slip), and the spring energy of contacts that opened,
//   - and, apart, the numerical loss of the tangential spring update: the spring advances by
//     dt v_t with the end-of-step velocity, i.e. it leads the displacement by dt/2 v_t, which
//     acts as an extra dashpot k_t dt / 2 (first order in dt; k_t |change of spring|^2 / 2 per
//     step).
// Rates are integrated with the trapezoid rule, as velocity Verlet centres the kicks on the
// force evaluations. Then E(t) - E(t0) = shear work - box work - dissipation - numerical loss
// up to the integration error, with E = fluctuation kinetic + rotational + elastic energy
// (Simulation::measure()). Serial runs only (one rank); linear normal law, no rolling/torsion.
// docs/validation.md has the measured budgets and the residual's convergence with dt.
#include <cmath>
#include <cstdint>
#include <map>
#include <stdexcept>
#include <utility>
#include <vector>

#include "contact/contact_law.hpp"
#include "engine/simulation.hpp"

namespace rheodem {

struct EnergyParts {
  double shear_work = 0;     // done on the particles by the sheared boundary
  double box_work = 0;       // done by the particles on the moving box faces
  double dashpot = 0;        // normal + tangential dashpots
  double sliding = 0;        // Coulomb slider
  double opened = 0;         // tangential spring energy discarded when a contact opened
  double spring_update = 0;  // numerical loss of the tangential spring update
  double dissipation() const { return dashpot + sliding + opened; }
};

class EnergyBudget : public Observer {
 public:
  // Starts integrating at step `start_step` (>= 2: the step before gives the previous-step
  // state that re-evaluating a contact needs). The run's streaming profile must be its
  // Lees-Edwards rate (Simulation::set_streaming_profile) and its fluctuation momentum zero:
  // measure_stress() subtracts the mean velocity, which the power balance does not.
  explicit EnergyBudget(long start_step) : start_step_(start_step) {
    if (start_step < 2) throw std::invalid_argument("EnergyBudget: start_step must be >= 2");
    interval = 1;
  }
  bool wants_pair_forces() const override { return true; }  // for the self-check against the kernel

  static double total_energy(const Simulation& sim) {
    const Measurement m = sim.measure();
    return m.kinetic_energy + m.rotational_energy + m.elastic_energy;
  }

  void observe(const Simulation& sim) override {
    if (sim.domain().parallel()) throw std::logic_error("EnergyBudget: serial runs only");
    const Rates now = rates(sim);
    if (sim.step_count() == start_step_) e0_ = total_energy(sim);
    if (sim.step_count() > start_step_) {
      const double dt = sim.dt();
      parts_.shear_work += 0.5 * dt * (prev_.shear_power + now.shear_power);
      parts_.dashpot += 0.5 * dt * (prev_.dashpot + now.dashpot);
      parts_.sliding += 0.5 * dt * (prev_.sliding + now.sliding);
      parts_.spring_update += 0.5 * dt * (prev_.spring_update + now.spring_update);
      parts_.opened += now.opened;  // an event, not a rate
      for (int d = 0; d < 3; ++d)
        parts_.box_work += 0.5 * (prev_.spring_virial[d] + now.spring_virial[d]) *
                           std::log(sim.cell().length()[d] / prev_length_[d]);
    }
    prev_ = now;
    prev_length_ = sim.cell().length();
  }

  const EnergyParts& parts() const { return parts_; }
  bool started(const Simulation& sim) const { return sim.step_count() >= start_step_; }
  // E(t) - E(t0) minus what the budget says it should be.
  double residual(const Simulation& sim) const {
    return total_energy(sim) - e0_ - (parts_.shear_work - parts_.box_work - parts_.dissipation() - parts_.spring_update);
  }
  double initial_energy() const { return e0_; }
  // Largest |force re-evaluated here - force the kernel applied| over all contacts seen, over the
  // largest contact force: proves the re-evaluation used the kernel's inputs.
  double max_force_mismatch() const { return max_force_ > 0 ? max_difference_ / max_force_ : 0; }

 private:
  struct Rates {
    double shear_power = 0, dashpot = 0, sliding = 0, spring_update = 0, opened = 0;
    Vec3 spring_virial;  // diagonal of sum r_ij (x) k delta n: the normal springs' virial
  };
  using PairKey = std::pair<std::int64_t, std::int64_t>;  // (lower id, higher id)

  Rates rates(const Simulation& sim) {
    Rates r;
    const Measurement m = sim.measure_stress();
    const double V = sim.cell().volume();
    r.shear_power = -sim.streaming_rate() * V * m.stress.m[1][0];
    select_contact_law(sim.contact(), [&](auto law) { contacts(law, sim, r); });
    remember_accelerations(sim);
    return r;
  }

  // v(t) + dt f(t)/m from v(t + dt), f(t + dt) and the kept f(t): the velocity the kernel's
  // dashpots saw (Simulation::predict_velocities_and_reset_forces). Ghosts hold it already (the halo copies the
  // prediction, image velocity jump included).
  std::pair<Vec3, Vec3> predicted(const Particles& p, std::size_t a, double h) const {
    if (a >= p.n_owned) return {p.v[a], p.w[a]};
    const auto id = static_cast<std::size_t>(p.id[a]);
    return {p.v[a] + (h * p.inv_mass[a]) * (prev_f_[id] - p.ft[a].f), p.w[a] + (h * p.inv_inertia[a]) * (prev_t_[id] - p.ft[a].t)};
  }

  void remember_accelerations(const Simulation& sim) {
    const Particles& p = sim.particles();
    std::int64_t max_id = 0;
    for (std::size_t i = 0; i < p.n_owned; ++i) max_id = std::max(max_id, p.id[i]);
    prev_f_.resize(max_id + 1);
    prev_t_.resize(max_id + 1);
    for (std::size_t i = 0; i < p.n_owned; ++i) {
      prev_f_[p.id[i]] = p.ft[i].f;
      prev_t_[p.id[i]] = p.ft[i].t;
    }
  }

  template <class Normal, class Tangential, class Rolling, class Torsion>
  void contacts(ContactLaw<Normal, Tangential, Rolling, Torsion>, const Simulation& sim, Rates& r) {
    using Law = ContactLaw<Normal, Tangential, Rolling, Torsion>;
    if constexpr (Law::has_rolling || Law::has_torsion || std::is_same_v<Normal, HystereticNormal>) {
      throw std::logic_error("EnergyBudget: linear normal law and sliding friction only");
    } else {
      const Particles& p = sim.particles();
      const NeighborList& nl = sim.neighbors();
      const ContactParams& cp = sim.contact();
      const typename Law::Prepared prep(cp);
      const double dt = sim.dt(), h = 0.5 * dt;
      const bool first = !have_springs_;
      const std::vector<Simulation::ContactRecord> applied = sim.recorded_contacts();
      std::size_t record = 0;
      std::map<PairKey, Vec3> springs;
      for (std::size_t i = 0; i < p.n_owned; ++i)
        for (std::uint32_t k = nl.first(i); k < nl.first(i + 1); ++k) {
          if (!nl.is_touching(k)) continue;
          const std::uint32_t j = nl.partner(k);
          const bool i_low = p.id[i] < p.id[j];
          const PairKey key = i_low ? PairKey{p.id[i], p.id[j]} : PairKey{p.id[j], p.id[i]};
          // The spring is stored for (i, j) as listed; keep it as seen from the lower id.
          const Vec3 spring_now = nl.history(k).tangential_spring;
          springs[key] = i_low ? spring_now : -1.0 * spring_now;
          const Vec3 force_applied = applied.at(record++).force;
          if (first) continue;  // no previous spring yet
          ContactHistory hist;
          if (auto it = springs_.find(key); it != springs_.end()) {
            hist.tangential_spring = i_low ? it->second : -1.0 * it->second;
            springs_.erase(it);
          }
          // The kernel's input (contact/contact_forces.hpp, contact_input), operation for operation.
          const Vec3 rij = p.x[i] - p.x[j];
          const double d2 = norm2(rij), dist = std::sqrt(d2);
          ContactInput c;
          c.n = (dist * (1.0 / d2)) * rij;
          c.r_i = p.radius[i];
          c.r_j = p.radius[j];
          c.overlap = (c.r_i + c.r_j) - dist;
          const auto [vi, wi] = predicted(p, i, h);
          const auto [vj, wj] = predicted(p, j, h);
          c.v_rel = vi - vj;
          c.w_i = wi;
          c.w_j = wj;
          c.m_eff = p.mass[i] * p.mass[j] / (p.mass[i] + p.mass[j]);
          c.dt = dt;
          const double fn = Normal::force(c, hist, prep.normal);
          const double approach = -dot(c.v_rel, c.n);
          r.dashpot += prep.normal.gamma(c.m_eff) * approach * approach;
          for (int d = 0; d < 3; ++d) r.spring_virial[d] += prep.normal.k1 * c.overlap * rij[d] * c.n[d];
          Vec3 force = fn * c.n;
          if constexpr (Law::has_tangential) {
            const Vec3 v_t = Law::tangential_velocity(c);
            const Vec3 turned = project_to_tangent_plane(hist.tangential_spring, c.n);
            const auto trial = Tangential::trial(c, v_t, fn, hist, prep.tangential);
            force += Tangential::finish(trial, hist, prep.tangential);
            const Vec3 spring = hist.tangential_spring;
            const double k = cp.tangential.k;
            r.dashpot += prep.tangential.gamma(c.m_eff) * norm2(v_t);
            // Per step, with a = turned, b = trial, c = new spring: slider k c.(b - c) (the spring
            // force after the slip times the slip, >= 0; zero when sticking, c = b) and spring
            // update k |a - c|^2 / 2 (the backward-Euler loss of advancing the spring with the
            // force at its end). With the dashpot they add up to the contact's -f.v_t dt - (change
            // of its spring energy) exactly.
            r.sliding += k * dot(spring, trial.spring - spring) / dt;
            r.spring_update += 0.5 * k * norm2(turned - spring) / dt;
          }
          max_force_ = std::max(max_force_, norm(force_applied));
          max_difference_ = std::max(max_difference_, norm(force - force_applied));
        }
      // Contacts that opened since the last step forget their spring (contact/contact_forces.hpp).
      if (!first)
        for (const auto& [key, spring] : springs_) r.opened += 0.5 * cp.tangential.k * norm2(spring);
      springs_ = std::move(springs);
      have_springs_ = true;
    }
  }

  long start_step_;
  double e0_ = 0;
  EnergyParts parts_;
  Rates prev_;
  Vec3 prev_length_;
  std::vector<Vec3> prev_f_, prev_t_;
  std::map<PairKey, Vec3> springs_;
  bool have_springs_ = false;
  double max_force_ = 0, max_difference_ = 0;
};

}  // namespace rheodem
