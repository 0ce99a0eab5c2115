#pragma once
// The time loop. One step reads like the physics:
//   1. half kick + drift (velocity Verlet, translation and rotation), and in the same pass the
//      prediction of v(t+dt) for the dashpots
//   2. boundaries move (Lees-Edwards offset, stress control rescales L_y)
//   3. on a rebuild: wrap particles into the cell, rebuild the halo and the pair list
//   4. refresh ghost positions and velocities
//   5. contact forces (OpenMP, deterministic), ghost forces back to their owners
//   6. half kick (inside run(), deferred to the next step's pass 1 when no observer reads
//      the particles at this step: Observer::reads_particles)
//   7. observers (time series, snapshots, steady state, ...)
//
// Velocity predictor: plain velocity Verlet evaluates velocity-dependent forces (dashpots,
// friction) with the half-step velocity v(t+dt/2), which makes restitution and contact time
// only first-order accurate in dt. With the predictor the force sees
// v(t+dt/2) + dt/2 f(t)/m, an O(dt^2) estimate of v(t+dt), and the collision becomes second
// order (see tests/test_contact_laws.cpp). LAMMPS uses the plain scheme; it stays available.
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/periodic_cell.hpp"
#include "contact/contact_parameters.hpp"
#include "contact/contact_forces.hpp"
#include "core/neighbor_list.hpp"
#include "core/particles.hpp"
#include "engine/wide_integrator.hpp"
#include "parallel/domain.hpp"
#include "parallel/halo.hpp"

namespace rheodem {

class Simulation;

// Whole-system state that observers and boundary controls read. Stress is compressive
// positive (like LAMMPS' pressure tensor): sigma = (sum m v'v' + sum r_ij f_ij) / V, with v'
// the velocity relative to the imposed shear profile. Shear stress tau = -sigma_xy > 0 for
// positive shear rate.
struct Measurement {
  Mat3 stress, contact_stress, kinetic_stress;
  double pressure = 0, tau = 0;
  double kinetic_energy = 0;     // of the fluctuations (relative to the shear profile)
  double rotational_energy = 0;
  double elastic_energy = 0;
  double potential_energy = 0;   // in the body force field
  long contacts = 0;             // physical contacts (pairs), counted once
  double coordination = 0;       // 2 contacts / N
  // Coordination of the load-bearing network: rattlers (fewer than 4 contacts, removed
  // repeatedly since removing one can make its neighbours rattlers) are excluded.
  double coordination_no_rattlers = 0;
  double rattler_fraction = 0;
  double volume_fraction = 0;
};

// Something that acts on the boundaries after the drift: e.g. stress control of L_y.
struct BoundaryControl {
  virtual ~BoundaryControl() = default;
  virtual void apply(Simulation& sim, double dt) = 0;
  virtual bool needs_stress_every_step() const { return false; }
};

// Forces other than particle pairs and gravity (geometric walls, ...), added to the owned
// particles after the pair forces in every force evaluation (with the predicted velocities).
// Per-particle state that must follow the particles through wrapping, migration and sorting
// (wall contact histories) rides in Particles::history_store under negative partner ids: stash
// puts it there after the pair list's own stash, restore takes it back after the rebuild.
struct ForceContribution {
  virtual ~ForceContribution() = default;
  virtual void add_forces(Simulation& sim) = 0;
  virtual void stash_histories(Particles&) {}
  virtual void restore_histories(const Particles&) {}
};

struct Observer {
  virtual ~Observer() = default;
  long interval = 1;  // in steps
  virtual void observe(const Simulation& sim) = 0;
  // True if observe() reads Simulation::recorded_contacts() (per-contact forces): the steps it
  // observes then keep their pair forces (see KernelBuffers::keep); other steps pay nothing.
  virtual bool wants_pair_forces() const { return false; }
  // True if observe() reads the stress (measure(), measure_stress()): the step it observes then
  // sums the contact virial, which costs a pass and an allreduce. An observer that only looks at
  // particles (invariant checks, checkpoints) says false.
  virtual bool wants_stress() const { return true; }
  // True if observe() at `step` may read the particles (velocities above all). Inside run(), a
  // step that no observer reads defers its final half kick and joins it to the next step's kick
  // and drift: one pass over the particles fewer, bitwise the same trajectory. An observer that
  // reads them only now and then (RunGuard) says when.
  virtual bool reads_particles(long /*step*/) const { return true; }
  virtual void finish(const Simulation&) {}
};

class Simulation {
 public:
  // What each rank is handed: the whole scene (each rank keeps those in its sub-box of equal
  // slabs; the first rebuild balances and migrates), or its own part (a checkpoint read back on
  // as many ranks as wrote it: each rank's particles of the balanced planes then, which the
  // first rebuild computes again from the same positions).
  enum class Handed { whole_scene, own_part };
  Simulation(Particles particles, PeriodicCell cell, ContactParams contact, double dt, double skin,
             Domain domain = {}, Handed handed = Handed::whole_scene);

  // --- set-up -------------------------------------------------------------------------------
  void set_gravity(const Vec3& g) { gravity_ = g; }
  void add_control(std::unique_ptr<BoundaryControl> c) { controls_.push_back(std::move(c)); }
  void add_observer(std::shared_ptr<Observer> o) { observers_.push_back(std::move(o)); }
  void add_force_contribution(std::shared_ptr<ForceContribution> c) { contributions_.push_back(std::move(c)); }
  // Phases of a scene (preparation, shear) each bring their own controls and observers.
  void clear_controls_and_observers() { controls_.clear(); observers_.clear(); }
  // Shear profile subtracted from velocities in the kinetic stress and energy: v_x = rate*(y - y0).
  void set_streaming_profile(double rate) { streaming_rate_ = rate; }
  // Between runs, not from a control or observer inside one (the deferred final half kick would
  // find the other scheme's velocities): throws std::logic_error there.
  void set_velocity_predictor(bool on);
  // The pair kernel's instruction set (default: the widest this processor has). One of
  // supported_kernel_isas(); a law with scalar-only parts runs the scalar kernel whatever is set.
  void set_kernel_isa(KernelIsa isa) { buffer_.isa = isa; }
  // The integrator's main pass 8 particles at a time where the processor has AVX-512 (the
  // default there; bitwise the same as one at a time: engine/wide_integrator.hpp). Off: one at
  // a time (the tests compare).
  void use_wide_integrator(bool on) { wide_integrator_ = on && wide_integrator_available(); }
  bool wide_integrator() const { return wide_integrator_; }
  // The kernel the steps run: "avx512 (8 lanes)", ..., or "scalar (one contact at a time ...)".
  std::string kernel_description() const;

  // --- running ------------------------------------------------------------------------------
  void initialise();  // halo, pair list and forces at t = 0 (called by run if needed)
  void step();
  // Runs n steps; `stop` is polled every step (e.g. a signal flag or a steady-state detector).
  // Between steps the velocities may still lack their final half kick (Observer::reads_particles),
  // so `stop` must not read the particles; they are complete when run() returns.
  void run(long n_steps, const std::function<bool()>& stop = {});

  // --- state --------------------------------------------------------------------------------
  const Particles& particles() const { return p_; }
  Particles& particles() { return p_; }
  const PeriodicCell& cell() const { return cell_; }
  PeriodicCell& cell() { return cell_; }
  const ContactParams& contact() const { return contact_; }
  const NeighborList& neighbors() const { return nl_; }
  const Domain& domain() const { return domain_; }
  long global_count() const { return domain_.sum(static_cast<long>(p_.n_owned)); }
  double dt() const { return dt_; }
  double time() const { return time_; }
  long step_count() const { return step_; }
  const Vec3& gravity() const { return gravity_; }
  double streaming_rate() const { return streaming_rate_; }

  // Whole-system measurement of the current state (forces of this step).
  Measurement measure() const;
  // Only the stress tensor and pressure (cheap: no elastic energy pass).
  Measurement measure_stress() const;
  // The stress tensor, kinetic plus contact: measure_stress().stress to round-off. Between a
  // step's kick and drift and its force evaluation (where the controls act) it comes from sums
  // that the kick pass made on the way (a control that needs the stress every step), without a
  // pass of its own; anywhere else it is measure_stress().stress.
  Mat3 stress_tensor() const;
  // Whether stress_tensor() would use the kick pass's sums now (for tests).
  bool kinetic_sums_current() const { return kinetic_sums_valid_; }
  // A contact as the last force evaluation applied it, counted once over all ranks: i owned,
  // j owned or a ghost (at its image position), branch = x_i - x_j, force = force on i.
  // The contact virial of measure_stress() is the sum of branch (x) force over these.
  struct ContactRecord {
    std::uint32_t i, j;
    Vec3 branch, force;
  };
  // Available in observe() of an observer whose wants_pair_forces() is true, and after
  // initialise() when such an observer was added before; otherwise std::logic_error.
  // Kept, not recomputed: the law updates contact histories (tangential spring, hysteretic
  // normal law) as it evaluates, so a second evaluation would advance them twice or need a copy,
  // and could differ from what the step applied. On those steps the force kernel takes its
  // stored-pair-force path (bitwise the same forces); every other step pays nothing.
  std::vector<ContactRecord> recorded_contacts() const;
  // Contacts per owned particle (both partners counted; image contacts map to the original).
  std::vector<int> contact_numbers() const;
  // For bench/: one neighbour-list rebuild, or one force evaluation, in isolation.
  void rebuild_for_benchmark() { rebuild(); }
  void forces_for_benchmark() { compute_forces(false); }

  // The force kernel's per-owned-particle sums (virial, contacts) of the last evaluation; filled
  // on the steps where an observer or control asked for them.
  const ContactSums& contact_sums() const { return sums_; }
  // Pressure-related parts only, updated every step when a control needs them.
  // Summed over ranks at the next step's reduction when nobody reads them before: inside run(),
  // read them in an observer's observe() (or after run() returns); elsewhere std::logic_error.
  const Mat3& last_contact_virial() const {
    require_contact_sums("last_contact_virial");
    return last_virial_;
  }
  long last_contact_count() const {
    require_contact_sums("last_contact_count");
    return last_contacts_;
  }

  // --- checkpoint/restart (analysis/output/checkpoint.*) ----------------------------------------------
  // The cell as it was at the last pair-list rebuild; with the neighbour list's positions at
  // build it lets a restart repeat that rebuild exactly (same order, halo and pair list).
  const PeriodicCell& cell_at_build() const { return cell_at_build_; }
  // The force contributions' per-particle histories (wall contacts) appended to `p`'s stash,
  // after the pair list's (p: the owned particles' ids, history_first/history_store filled).
  void stash_contribution_histories(Particles& p) const {
    for (const auto& c : contributions_) c->stash_histories(p);
  }
  struct ResumeState {
    double time = 0;
    long step = 0;
    PeriodicCell cell;                 // the cell now
    std::vector<std::int64_t> id;      // owned particles of this rank (any order) and ...
    std::vector<Vec3> position;        // ... their positions now
    Mat3 last_virial;
    long last_contacts = 0;
  };
  // Continues from a checkpoint. The Simulation must have been constructed with the cell at
  // the last rebuild and the particles at their positions then (velocities, forces, torques
  // and stashed contact histories as now): the rebuild is repeated, then positions, cell,
  // time and step are set to `now`. Forces are not recomputed (that would advance the springs).
  void resume(const ResumeState& now);
  // Changes box length d to L, moving particles affinely (x_d scaled about 0). Along y in
  // shear, v_x changes by gamma_dot * (change of y), so velocity fluctuations are kept.
  void remap_length(int d, double L);
  // Tests: this rank's measured work counts `factor` times in the ranks' time balance
  // (parallel.balance_by = "time"), as if its core were that much slower.
  void scale_measured_work(double factor) { work_scale_ = factor; }
  // Tests: the rebuild test's displacement always goes through the step's reduction, as on ranks
  // whose halo refresh does not reach every other rank (refresh_halo_or_rebuild).
  void take_displacement_in_reduction() { displacement_in_reduction_ = true; }

 private:
  // This rank's cost per owned particle for Domain::balance: 1 (balance the particle counts),
  // or, with parallel.balance_by = "time", its measured seconds of local work (integrator and
  // pair forces, no waits) per particle in the median step of each rebuild interval, averaged.
  double balance_weight();
  void record_step_work();  // the step's work seconds into step_work_ (with the time balance)
  void rebuild();
  bool pair_list_outdated(double displacement) const;
  void refresh_halo_or_rebuild();
  bool displacement_in_refresh() const { return !displacement_in_reduction_ && halo_.carries_every_rank(); }
  double max_nonaffine_displacement() const;  // this rank's, against the mean flow since the build
  void reduce_step_sums();
  void settle_contact_sums();
  void pack_contact_sums(double* s) const;
  void unpack_contact_sums(const double* s);
  void require_contact_sums(const char* who) const;
  bool observers_observe(long step) const;
  // owned_forces_reset: the owned particles' forces hold gravity and their torques zero already
  // (kick_drift_and_predict); otherwise they are reset here. Ghosts always are.
  // defer_sums: the contact sums (want_sums) stay this rank's until the next step's reduction.
  void compute_forces(bool want_sums, bool owned_forces_reset = false, bool defer_sums = false);
  void kick(double half_dt);
  void kick_and_drift(double half_dt, double dt);
  template <bool deferred>
  void kick_drift_and_predict(double half_dt, double dt);
  void kick_from_half_step(double half_dt);
  // The deferred final half kick of the last step, then this step's kick and drift, in one pass.
  void final_kick_then_kick_and_drift(double half_dt, double dt);
  void final_kick(double half_dt);
  // One pass of the kick and drift: body(i) for every owned particle; when kinetic_wanted_, the
  // same pass sums what the kinetic stress needs (KineticBlock) from the velocities it leaves.
  // wide(i0, i1) may do the same for a leading part of each block [i0, i1) faster, and returns
  // where body() takes over.
  struct NoWidePass {
    std::size_t operator()(std::size_t i0, std::size_t) const { return i0; }
  };
  template <class Body, class Wide = NoWidePass>
  void kick_pass(const Body& body, const Wide& wide = {});
  bool controls_need_stress() const;
  // step(): with `may_defer` (inside run(), another step follows), the final half kick waits for
  // the next step when no observer reads the particles at this one.
  void advance(bool may_defer);
  bool observers_read_particles() const;
  Vec3 domain_lo() const;
  Vec3 domain_hi() const;
  bool sums_wanted_next_step() const;
  bool pair_forces_wanted(long step) const;
  std::vector<std::pair<std::uint32_t, std::uint32_t>> contact_links() const;
  std::vector<double> count_contacts(const std::vector<std::pair<std::uint32_t, std::uint32_t>>& links,
                                     const std::vector<double>& excluded) const;
  // A free, integrated grain (species 0); wall particles (boundaries/walls.hpp) are not.
  bool is_grain(std::size_t i) const { return p_.species[i] == 0; }

  Particles p_;
  PeriodicCell cell_;
  PeriodicCell cell_at_build_;
  ContactParams contact_;
  NeighborList nl_;
  Halo halo_;
  Domain domain_;
  double dt_;
  double halo_width_ = 0;
  Vec3 gravity_{};
  double streaming_rate_ = 0;
  double time_ = 0;
  long step_ = 0;
  bool initialised_ = false;
  bool predict_ = true;
  bool wide_integrator_ = wide_integrator_available();
  bool final_kick_pending_ = false;  // the last step's final half kick is not applied yet
  // From kick_drift_and_predict to the final half kick, p_.v and p_.w hold the predicted
  // velocities and p_.v_half, p_.w_half the integrator's (what the kinetic stress reads).
  bool velocities_predicted_ = false;
  // The ranks' time balance: seconds of local work in this step, per step since the last
  // rebuild, and the running estimate of seconds per particle-step (0: none yet).
  double work_seconds_ = 0;
  std::vector<double> step_work_;
  double work_per_particle_step_ = 0;
  double work_scale_ = 1;

  std::function<void(Particles&, NeighborList&, const ContactParams&, double, ContactSums&, KernelBuffers&)> kernel_;
  std::function<double(const Particles&, const NeighborList&, const ContactParams&,
                       std::vector<std::pair<std::uint32_t, std::uint32_t>>&)> elastic_energy_;
  ContactSums sums_;
  KernelBuffers buffer_;
  // The kinetic stress's sums over the grains of one block of kThreadGrain owned particles,
  // from their velocities u relative to the streaming profile: mass, momentum m u and second
  // moment m u u (xx, yy, zz, xy, xz, yz). 128 bytes: neighbouring blocks of two threads never
  // share a cache line. Made by the kick pass while a control reads the stress every step;
  // current (kinetic_sums_valid_) until the velocities or positions change again.
  struct alignas(64) KineticBlock {
    double mass = 0, momentum[3] = {0, 0, 0}, moment[6] = {0, 0, 0, 0, 0, 0};
  };
  std::vector<KineticBlock> kinetic_blocks_;
  bool kinetic_wanted_ = false;
  bool kinetic_blocks_current_ = false;  // this step's kick pass filled kinetic_blocks_
  // kinetic_sums_: the blocks summed over ranks (mass, momentum, second moment), current while
  // kinetic_sums_valid_.
  double kinetic_sums_[10] = {};
  bool kinetic_sums_valid_ = false;
  // The rebuild test's largest non-affine displacement over ranks, taken by reduce_step_sums where
  // the halo refresh does not carry it, and the growth of the remaps since (refresh_halo_or_rebuild).
  double step_displacement_ = 0;
  double remap_growth_ = 1;
  bool displacement_in_reduction_ = false;
  Mat3 last_virial_;
  long last_contacts_ = 0;
  // The last evaluation's contact virial and count on this rank, while not yet summed over ranks.
  Mat3 local_virial_;
  long local_contacts_ = 0;
  bool contact_sums_pending_ = false;
  long pair_forces_step_ = -1;   // step whose pair forces buffer_ holds (-1: none)
  bool incidence_built_ = false;  // the stored-force gather needs the incidence lists
  std::vector<std::unique_ptr<BoundaryControl>> controls_;
  std::vector<std::shared_ptr<Observer>> observers_;
  std::vector<std::shared_ptr<ForceContribution>> contributions_;
};

}  // namespace rheodem
