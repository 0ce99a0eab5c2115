#include "analysis/output/run_guard.hpp"

#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <sstream>

namespace rheodem {

namespace {

volatile std::sig_atomic_t g_signal = 0;

extern "C" void record_signal(int sig) { g_signal = sig; }

double wall_seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

std::string vec_text(const Vec3& v) {
  char b[96];
  std::snprintf(b, sizeof b, "(%.6g, %.6g, %.6g)", v.x, v.y, v.z);
  return b;
}

const char* signal_name(int s) {
  switch (s) {
    case SIGTERM: return "SIGTERM";
    case SIGINT: return "SIGINT";
    case SIGUSR1: return "SIGUSR1";
    default: return "signal";
  }
}

}  // namespace

void install_checkpoint_signal_handlers() {
  struct sigaction sa {};
  sa.sa_handler = record_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESTART;  // MPI and file calls continue; the loop looks at the flag
  for (int s : {SIGTERM, SIGINT, SIGUSR1}) sigaction(s, &sa, nullptr);
}

int received_signal() { return g_signal; }
void clear_received_signal() { g_signal = 0; }

// Rank 0 of the run: of the MPI ranks, and of a thread team's members (the one that writes).
bool RunGuard::first_rank(const Simulation& sim) const {
  int rank = 0;
  MPI_Comm_rank(comm_, &rank);
  return rank == 0 && sim.domain().rank() == 0;
}

RunGuard::RunGuard(RunGuardSetup setup, MPI_Comm comm, std::function<void(CheckpointExtras&)> extras)
    : setup_(std::move(setup)), comm_(comm), extras_(std::move(extras)),
      files_(setup_.output_file, static_cast<int>(setup_.inputs.keep)) {
  interval = 1;
  last_wall_ = wall_seconds();
}

CheckpointData RunGuard::capture(const Simulation& sim) const {
  CheckpointData d;
  capture_into(sim, d);
  return d;
}

void RunGuard::capture_into(const Simulation& sim, CheckpointData& d) const {
  capture_checkpoint(sim, d);
  d.config_toml = setup_.config_toml;
  d.extras = {};
  if (extras_) extras_(d.extras);
}

void RunGuard::checkpoint(const Simulation& sim) {
  const CheckpointData d = capture(sim);
  files_.write(d, sim.domain(), comm_);
  last_path_ = files_.path_for(d.step);
  last_step_ = sim.step_count();
  last_wall_ = wall_seconds();
}

void RunGuard::checkpoint_at_end(const Simulation& sim) {
  const bool periodic = setup_.inputs.interval_steps > 0 || setup_.inputs.interval_minutes > 0;
  if (setup_.checkpoints && periodic && !stop_) checkpoint(sim);
}

// The steps where observe() may read the particles: those it checks the invariants at, or may
// checkpoint at (checkpoint_due's steps).
bool RunGuard::reads_particles(long step) const {
  if (invariant_check_step(step)) return true;
  return setup_.checkpoints && (step_interval_reached(step) || signal_check_step(step));
}

bool RunGuard::invariant_check_step(long step) const { return step % setup_.inputs.invariant_interval == 0; }
bool RunGuard::signal_check_step(long step) const { return step % setup_.inputs.signal_check_interval == 0; }

// The periodic checkpoint by step count is due (last_step_ < 0: none observed yet, so not due).
bool RunGuard::step_interval_reached(long step) const {
  const CheckpointInputs& in = setup_.inputs;
  return in.interval_steps > 0 && last_step_ >= 0 && step - last_step_ >= in.interval_steps;
}

// Steps are known to every rank; wall time and signals are not, so rank 0's clock and any
// rank's signal are combined in one allreduce every signal_check_interval steps. True only at
// the steps reads_particles() names: the step interval reached, or a signal and wall-clock check.
bool RunGuard::checkpoint_due(const Simulation& sim) {
  const CheckpointInputs& in = setup_.inputs;
  const long step = sim.step_count();
  if (last_step_ < 0) last_step_ = step;
  bool due = step_interval_reached(step);
  if (!signal_check_step(step)) return due;
  int all[2] = {in.on_signal ? static_cast<int>(g_signal) : 0, 0};
  if (first_rank(sim) && in.interval_minutes > 0 && wall_seconds() - last_wall_ >= 60.0 * in.interval_minutes) all[1] = 1;
  sim.domain().max_in_place(all, 2);
  if (all[0] != 0) {
    stop_ = true;
    stop_signal_ = all[0];
    return true;
  }
  return due || all[1] != 0;
}

void RunGuard::observe(const Simulation& sim) {
  if (invariant_check_step(sim.step_count())) check_invariants(sim);
  if (!setup_.checkpoints) return;
  if (checkpoint_due(sim)) {
    checkpoint(sim);
    if (stop_ && first_rank(sim))
      std::fprintf(stderr, "rheodem: %s received: checkpoint %s written at step %ld; resume with --restart %s (or --resume)\n",
                   signal_name(stop_signal_), last_path_.c_str(), sim.step_count(), last_path_.c_str());
  }
}

// NaN, a step longer than a tenth of a diameter relative to the shear flow, or a change of
// the particle set. The particle set is compared through count, sum and sum of squares of the
// ids (a lost and a duplicated particle would have to cancel in both).
void RunGuard::check_invariants(const Simulation& sim) {
  const Particles& p = sim.particles();
  const double limit = setup_.max_step_fraction_of_diameter * setup_.diameter / sim.dt();
  const double rate = sim.streaming_rate(), y0 = 0.5 * sim.cell().length().y;
  long bad = -1;
  std::string what;
  unsigned long long sums[2] = {0, 0};
  for (std::size_t i = 0; i < p.n_owned; ++i) {
    const auto id = static_cast<unsigned long long>(p.id[i]);
    sums[0] += id;
    sums[1] += id * id;
    if (bad >= 0) continue;
    Vec3 v = p.v[i];
    v.x -= rate * (p.x[i].y - y0);
    const bool finite = std::isfinite(norm2(p.x[i])) && std::isfinite(norm2(p.v[i])) && std::isfinite(norm2(p.w[i]));
    if (!finite || norm(v) > limit) {
      bad = static_cast<long>(i);
      what = !finite ? "has a non-finite position or velocity"
                     : "moves " + std::to_string(norm(v) * sim.dt() / setup_.diameter) +
                           " diameters per step relative to the shear flow (limit " +
                           std::to_string(setup_.max_step_fraction_of_diameter) + ")";
    }
  }
  const Domain& dom = sim.domain();
  long global[2] = {static_cast<long>(p.n_owned), bad >= 0 ? 1L : 0L};
  dom.sum_in_place(global, 2);
  unsigned long long gsums[2] = {sums[0], sums[1]};
  dom.sum_in_place(gsums, 2);
  std::string problem;
  if (global[1] > 0) {
    // The first rank with a bad particle describes it.
    const int first = dom.min(bad >= 0 ? dom.rank() : dom.size());
    if (dom.rank() == first) {
      std::ostringstream o;
      o << "particle id " << p.id[bad] << " at " << vec_text(p.x[bad]) << " with velocity " << vec_text(p.v[bad]) << " "
        << what << " at step " << sim.step_count() << " (time " << sim.time() << "). Likely cause: ";
      if (setup_.dt_over_tc > 0.05)
        o << "the time step is too large (dt/t_c = " << setup_.dt_over_tc << "; use time.dt_over_tc <= 0.02)";
      else if (last_good_ == std::nullopt)
        o << "overlapping particles at the start (a start file with overlaps, or a packing compressed too fast)";
      else
        o << "a contact or boundary instability (dt/t_c = " << setup_.dt_over_tc
          << ": try a smaller time.dt_over_tc or stress_control.gain)";
      problem = o.str();
    }
    dom.broadcast(problem, first);
  } else if (have_reference_ && (global[0] != n_reference_ || gsums[0] != id_sum_ || gsums[1] != id_square_sum_)) {
    problem = "the particle set changed at step " + std::to_string(sim.step_count()) + ": " + std::to_string(global[0]) +
              " particles, expected " + std::to_string(n_reference_) +
              (global[0] == n_reference_ ? " (same count, different ids)" : "") +
              ". Likely cause: a particle lost or duplicated in migration between ranks";
  }
  if (problem.empty()) {
    if (!have_reference_) {
      have_reference_ = true;
      n_reference_ = global[0];
      id_sum_ = gsums[0];
      id_square_sum_ = gsums[1];
    }
    if (setup_.checkpoints) {
      if (!last_good_) last_good_.emplace();
      capture_into(sim, *last_good_);
    }
    return;
  }
  if (last_good_) {
    files_.write(*last_good_, dom, comm_);
    last_path_ = files_.path_for(last_good_->step);
    problem += "; checkpoint of the last good step (" + std::to_string(last_good_->step) + ") written to " + last_path_;
  }
  throw InvariantError(problem);
}

}  // namespace rheodem
