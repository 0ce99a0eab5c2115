#include "cases/simple_shear/simple_shear.hpp"

#include <sys/resource.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <optional>
#include <sstream>
#include <stdexcept>

#include "analysis/output/checkpoint.hpp"
#include "analysis/output/run_guard.hpp"
#include "analysis/output/snapshots.hpp"
#include "analysis/series/target_error.hpp"
#include "boundaries/stress_control.hpp"
#include "cases/packing.hpp"
#include "core/work_clock.hpp"
#include "engine/progress.hpp"

namespace rheodem {

namespace {

Packing initial_packing(const SceneConfig& s) {
  const ParticleInputs& pi = s.particles;
  if (!pi.start_file.empty()) return read_start_file(pi.start_file, pi.density);
  if (pi.distribution == "bidisperse")
    return random_packing(bidisperse_radii(pi.count, pi.large_count, pi.d_min(), pi.d_max()), pi.density,
                          s.insertion_volume_fraction, s.seed);
  return random_packing(s.particles.count, s.particles.d_min(), s.particles.d_max(), s.particles.density,
                        s.insertion_volume_fraction, s.seed);
}

// Isotropic compression from the gas: pressure control on all three box lengths (or a
// volume-fraction target for constant-volume runs), until the target holds and the packing
// is quiet. Returns the steps taken.
long compress(Simulation& sim, const SceneConfig& s) {
  const long chunk = 500, max_steps = 2000000;
  long steps = 0;
  if (s.shear_mode == "constant_volume") {
    // Shrink the box affinely at a fixed rate until phi is reached, then let it relax.
    const double rate = 0.2 * s.particles.mean_diameter / sim.cell().length().x / (50 * s.derived.contact_time_mean);
    while (sim.measure_stress().volume_fraction < s.volume_fraction && steps < max_steps) {
      const double phi = sim.measure_stress().volume_fraction;
      const double f = std::max(std::cbrt(phi / s.volume_fraction), 1.0 - rate * sim.dt());
      for (int d = 0; d < 3; ++d) sim.remap_length(d, sim.cell().length()[d] * f);
      sim.run(1);
      ++steps;
    }
    sim.run(chunk * 10);
    return steps + chunk * 10;
  }
  StressControlParams cp = s.stress_control;
  cp.gain_p = 0.1;
  cp.gain_i = 0;
  cp.max_rate = 0.05 / s.derived.contact_time_mean;
  auto control = std::make_unique<StressControl>(cp, StressControl::Mode::isotropic);
  sim.add_control(std::move(control));
  int quiet_chunks = 0;
  while (steps < max_steps) {
    sim.run(chunk);
    steps += chunk;
    const Measurement m = sim.measure_stress();
    const bool at_target = std::abs(m.pressure / s.pressure - 1.0) < s.compression_tolerance;
    const bool calm = m.kinetic_stress.trace() / 3.0 < 0.01 * s.pressure;
    quiet_chunks = at_target && calm ? quiet_chunks + 1 : 0;
    if (quiet_chunks >= 4) break;
  }
  if (steps >= max_steps)
    throw std::runtime_error("isotropic compression did not reach p = " + std::to_string(s.pressure) +
                             " within " + std::to_string(max_steps) + " steps");
  sim.clear_controls_and_observers();
  return steps;
}

void start_shear_profile(Simulation& sim, double rate) {
  Particles& p = sim.particles();
  const double y0 = 0.5 * sim.cell().length().y;
  for (std::size_t i = 0; i < p.n_owned; ++i) p.v[i].x += rate * (p.x[i].y - y0);
  sim.cell().set_shear_rate(rate);
  sim.set_streaming_profile(rate);
}

// A fresh run: packing, isotropic compression (unless from a start file), shear profile.
Simulation prepare(const SceneConfig& s, const Domain& domain, SimpleShearResult& result) {
  Packing pk = initial_packing(s);
  PeriodicCell cell(pk.box, {true, true, true});
  cell.enable_lees_edwards(0.0);
  Simulation sim(std::move(pk.particles), cell, s.contact, s.dt, s.skin, domain);
  sim.set_velocity_predictor(s.velocity_predictor);
  sim.set_kernel_isa(s.kernel);
  auto t0 = std::chrono::steady_clock::now();
  if (s.particles.start_file.empty()) {
    result.preparation_steps = compress(sim, s);
    start_shear_profile(sim, s.shear_rate);
  } else {
    // The start file's velocities already include the shear profile.
    sim.cell().set_shear_rate(s.shear_rate);
    sim.set_streaming_profile(s.shear_rate);
  }
  result.preparation_seconds = seconds_since(t0);
  return sim;
}

}  // namespace

SimpleShearResult run_simple_shear(const SceneConfig& s, std::shared_ptr<RunFile> file, Domain domain,
                                   const ShearRunOptions& options) {
  SimpleShearResult result;
  double shear_seconds_before = 0;
  const bool guarded = options.comm != MPI_COMM_NULL;
  CheckpointData* ck = options.restart.get();
  if (ck) {
    if (!guarded) throw std::invalid_argument("run_simple_shear: a restart needs a communicator");
    check_restart_config(ck->config_toml, options.config_toml, options.restart_file);
    if (ck->extras.string("scene.phase") != "shear")
      throw CheckpointError("checkpoint '" + options.restart_file + "': unknown scene phase '" + ck->extras.string("scene.phase") + "'");
    result.resumed_from_step = ck->step;
    result.preparation_steps = static_cast<long>(ck->extras.number("scene.preparation_steps"));
    result.preparation_seconds = ck->extras.number("scene.preparation_seconds");
    // The shear phase's wall seconds before this leg (absent in checkpoints that did not record
    // them: only this leg's then count).
    shear_seconds_before = ck->extras.number_or("scene.shear_seconds", 0.0);
  }
  Simulation sim = ck ? resume_simulation(*ck, s.contact, s.dt, s.skin, domain) : prepare(s, domain, result);
  if (ck) {
    sim.set_velocity_predictor(s.velocity_predictor);
    sim.set_kernel_isa(s.kernel);
    sim.set_streaming_profile(s.shear_rate);
  }
  const long shear_start_step = ck ? static_cast<long>(ck->extras.number("scene.shear_start_step")) : sim.step_count();

  StressControl* control = nullptr;
  if (s.shear_mode == "stress_controlled") {
    auto c = std::make_unique<StressControl>(s.stress_control, StressControl::Mode::yy);
    control = c.get();
    if (ck) c->restore(ck->extras.number("stress_control.integral"), ck->extras.number("stress_control.last_error"));
    sim.add_control(std::move(c));
  }
  auto series = std::make_shared<TimeSeriesObserver>(file, s.time_series_interval);
  series->strain_offset = s.shear_rate * sim.time();
  if (ck) series->load(ck->extras);
  sim.add_observer(series);
  // On a thread team only member 0 holds the file; every member offers its particles to it.
  if ((file || domain.team()) && s.snapshot_interval > 0)
    sim.add_observer(std::make_shared<SnapshotObserver>(file, s.snapshot_interval));
  // Live coarse graining; its cost is reported beside the shear phase's.
  // Counted from the start of the shear, also after a restart; checkpoints hold the accumulators.
  std::vector<std::shared_ptr<cg::Observer>> cgs;
  for (const cg::Definition& d : s.cg) {
    cgs.push_back(std::make_shared<cg::Observer>(d, file, shear_start_step));
    if (guarded) cgs.back()->keep_written_windows();
    if (ck) cgs.back()->load(ck->extras);
    sim.add_observer(cgs.back());
  }
  const SteadyWindow window{s.steady_min_strain, s.steady_window_strain, s.steady_tolerance, s.steady_target.any()};
  auto target = std::make_shared<TargetErrorStop>(s.steady_target, window, s.particles.mean_diameter,
                                                  s.particles.density, s.contact.normal.k1, s.shear_rate);
  if (ck) target->load(ck->extras);
  const long steps = std::lround(s.strain / (s.shear_rate * s.dt));  // run.steps round-trips exactly
  // A run restarted from the checkpoint of a run that stopped on its targets stops at once.
  const long remaining = target->met() ? 0L : std::max(0L, steps - (sim.step_count() - shear_start_step));
  sim.add_observer(std::make_shared<ProgressObserver>("shear", remaining, s.quiet || domain.rank() != 0));
  std::shared_ptr<RunGuard> guard;
  const auto t0 = std::chrono::steady_clock::now();  // the shear phase of this leg
  if (guarded) {
    RunGuardSetup g;
    g.inputs = s.checkpoint;
    g.output_file = s.output_file;
    g.config_toml = options.config_toml;
    g.diameter = s.particles.mean_diameter;
    g.dt_over_tc = s.dt / s.derived.contact_time_mean;
    guard = std::make_shared<RunGuard>(g, options.comm, [&, series, control, cgs, target](CheckpointExtras& x) {
      x.strings["scene.phase"] = "shear";
      x.numbers["scene.shear_start_step"] = static_cast<double>(shear_start_step);
      x.numbers["scene.preparation_steps"] = static_cast<double>(result.preparation_steps);
      x.numbers["scene.preparation_seconds"] = result.preparation_seconds;
      x.numbers["scene.shear_seconds"] = shear_seconds_before + seconds_since(t0);
      x.numbers["scene.seed"] = static_cast<double>(s.seed);  // the only random numbers: the packing
      x.numbers["stress_control.integral"] = control ? control->integral() : 0.0;
      x.numbers["stress_control.last_error"] = control ? control->last_error() : 0.0;
      x.numbers["output.snapshots_written"] = file ? static_cast<double>(file->snapshot_count()) : 0.0;
      series->save(x);
      target->save(x);
      for (const auto& o : cgs) o->save(x);
    });
    sim.add_observer(guard);
  }
  // Every rank holds the same samples (global sums), so all decide the same step.
  sim.run(remaining, [&] { return (guard && guard->stop_requested()) || target->met(series->samples()); });
  result.shear_steps = sim.step_count() - shear_start_step;
  const double leg_seconds = seconds_since(t0);
  result.shear_seconds = shear_seconds_before + leg_seconds;  // all legs of a resumed run
  if (guard) {
    guard->checkpoint_at_end(sim);  // lets a finished run be extended (a longer run.strain on restart)
    result.checkpoint = guard->last_checkpoint();
    if (guard->stop_requested()) {
      result.interrupted = true;
      result.signal = guard->stopped_by_signal();
      return result;
    }
  }
  for (const auto& o : cgs) {
    const double secs = domain.max(o->seconds());
    if (file)
      file->write_attributes("/cg/" + o->cg().definition().name,
                             {{"evaluations", static_cast<double>(o->evaluations())}, {"seconds", secs},
                              {"fraction_of_shear_phase", secs / leg_seconds}});
    if (!s.quiet && domain.rank() == 0)
      std::printf("cg %s: %ld evaluations, %.3g s (%.2g%% of the shear phase)\n", o->cg().definition().name.c_str(),
                  o->evaluations(), secs, 100 * secs / leg_seconds);
  }

  const double end_strain = series->samples().empty() ? 0.0 : series->samples().back().strain;
  result.steady = detect_steady_state(series->samples(), s.steady_min_strain, window.length(end_strain),
                                      s.steady_tolerance, s.particles.mean_diameter, s.particles.density,
                                      s.contact.normal.k1, s.shear_rate);
  const SteadyState& st = result.steady;
  const RelativeErrors rel = relative_errors(st);
  result.stopped_by = stop_reason(s.steady_target, target->met());
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  // Peak resident memory, all ranks (a thread team's members share their rank's process).
  const double memory = domain.sum(domain.team() && domain.rank() != 0 ? 0.0 : ru.ru_maxrss * 1024.0);
  if (file) {
    file->write_attributes("/steady",
        {{"reached", st.reached ? 1.0 : 0.0}, {"window_start_strain", st.window_start_strain},
         {"window_end_strain", st.window_end_strain},
         {"I", st.I.mean}, {"I_err", st.I.error}, {"p_star", st.p_star.mean}, {"p_star_err", st.p_star.error},
         {"mu", st.mu.mean}, {"mu_err", st.mu.error}, {"mu_yy", st.mu_yy.mean}, {"mu_yy_err", st.mu_yy.error},
         {"phi", st.phi.mean}, {"phi_err", st.phi.error}, {"C", st.C.mean}, {"C_err", st.C.error},
         {"C_no_rattlers", st.C_no_rattlers.mean}, {"C_no_rattlers_err", st.C_no_rattlers.error},
         {"rattler_fraction", st.rattler_fraction.mean}, {"onset_strain", st.onset_strain},
         {"pressure", st.pressure.mean}, {"pressure_err", st.pressure.error},
         {"sigma_yy", st.sigma_yy.mean}, {"sigma_yy_err", st.sigma_yy.error}, {"sigma_yy_target", s.pressure},
         {"tau", st.tau.mean}, {"tau_err", st.tau.error}, {"samples", static_cast<double>(st.mu.samples)},
         {"preparation_steps", static_cast<double>(result.preparation_steps)},
         {"shear_steps", static_cast<double>(result.shear_steps)},
         {"preparation_seconds", result.preparation_seconds}, {"shear_seconds", result.shear_seconds},
         {"peak_memory_bytes_all_ranks", memory},
         {"target_error_met", target->met() ? 1.0 : 0.0}, {"target_mu", s.steady_target.mu},
         {"target_phi", s.steady_target.phi}, {"target_C", s.steady_target.C}, {"mu_rel_err", rel.mu},
         {"phi_rel_err", rel.phi}, {"C_rel_err", rel.C}, {"strain_cap", s.strain}},
        {{"reason", st.reason}, {"stopped_by", result.stopped_by}});
    file->flush();
  }
  return result;
}

}  // namespace rheodem
