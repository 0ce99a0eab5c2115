// rheodem: command-line entry point.
//   rheodem run CONFIG [--set key=value ...] [-o OUT.h5] [--restart CKPT.h5 | --resume]
// Exit codes: 0 done, 1 run-time error, 2 bad input (config, command line, checkpoint),
// 3 stopped by SIGTERM/SIGINT/SIGUSR1 after writing a checkpoint (resume with --resume),
// 4 invariant violated (NaN, exploding velocity, lost particle; last good step checkpointed).
//   rheodem check CONFIG [--set ...]      validate and print the resolved config
//   rheodem sweep plan|status|collect|record SWEEP   a sweep of runs (sweeps/sweep.hpp, cluster/)
//   rheodem cg RUN.h5 CONFIG [--set ...] [-o OUT.h5]   coarse-grain stored snapshots
//   rheodem keys                          every config key as Markdown (docs/config.md)
//   rheodem --help | --version
#include <mpi.h>

#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>

#include <CLI/CLI.hpp>

#include "analysis/output/checkpoint.hpp"
#include "cases/scene_postprocess.hpp"
#include "analysis/output/run_file.hpp"
#include "analysis/output/run_guard.hpp"
#include "sweeps/sweep_commands.hpp"
#include "cases/simple_shear/simple_shear.hpp"
#include "cases/split_bottom/split_bottom.hpp"
#include "core/config.hpp"
#include "core/huge_pages.hpp"
#include "core/threads.hpp"
#include "core/config_keys.hpp"
#include "cases/scene_config.hpp"
#include "app/thread_domains.hpp"
#include "rheodem_git.hpp"  // RHEODEM_GIT, written at every build (cmake/git_version.cmake)

namespace {

using namespace rheodem;

struct MpiSession {
  MpiSession(int& argc, char**& argv) { MPI_Init(&argc, &argv); }
  ~MpiSession() { MPI_Finalize(); }
  int rank() const { int r; MPI_Comm_rank(MPI_COMM_WORLD, &r); return r; }
  int size() const { int r; MPI_Comm_size(MPI_COMM_WORLD, &r); return r; }
};

// parallel.ranks_x/y/z must fit the n ranks (or thread domains) they split the box over.
void check_grid(const SceneConfig& scene, int n, const char* what) {
  if (n < 2 || !Domain::grid_for(n, scene.ranks).empty()) return;
  const auto& r = scene.ranks;
  throw ConfigError("config keys 'parallel.ranks_x/y/z' = " + std::to_string(r[0]) + " x " + std::to_string(r[1]) +
                    " x " + std::to_string(r[2]) + " do not fit " + std::to_string(n) + " " + what +
                    ": the axes that are set (not 0) must multiply to a divisor of " + std::to_string(n) +
                    ", to " + std::to_string(n) + " itself when all three are set");
}

// The ranks' domain decomposition that the scene's [parallel] table asks for (serial on 1 rank).
Domain scene_domain(const SceneConfig& scene, const MpiSession& mpi) {
  check_grid(scene, mpi.size(), "MPI ranks");
  return mpi.size() > 1 ? Domain(MPI_COMM_WORLD, scene.ranks, scene.balance, scene.shared_memory_halo, scene.balance_by_time) : Domain{};
}

// The CPUs the thread domains are bound to ("0,1"; ThreadTeam::cpus_to_bind), or "none".
std::string domain_binding(bool domains) {
  const std::vector<int> cpus = domains ? ThreadTeam::cpus_to_bind(omp_threads()) : std::vector<int>{};
  std::string s;
  for (int c : cpus) s += (s.empty() ? "" : ",") + std::to_string(c);
  return s.empty() ? "none" : s;
}

// The run file's /build attributes: the program, and how this run executes it.
std::map<std::string, std::string> build_info(int ranks, const SceneConfig& scene, bool domains) {
  return {{"version", RHEODEM_VERSION}, {"git", RHEODEM_GIT}, {"compiler", __VERSION__},
          {"mpi_ranks", std::to_string(ranks)}, {"omp_threads", std::to_string(omp_threads())},
          {"threads", omp_threads() < 2 ? "one" : domains ? "domains" : "shared"},
          {"thread_binding", domain_binding(domains)},
          {"openmp_runtime", RHEODEM_OPENMP_RUNTIME_NAME}, {"huge_pages", huge_pages_state()},
          {"pair_kernel", pair_kernel_description(scene.contact, scene.kernel)}};
}

// Threads per rank, how they share the work, and the OpenMP runtime (cmake/openmp_runtime.cmake).
void print_threads(bool domains) {
  const std::string how = omp_threads() < 2 ? ""
                          : domains ? ", as domains (each works like a rank on a sub-box of its own; bound to CPUs: " +
                                          domain_binding(true) + ")"
                                    : ", shared (splitting the loops over one set of arrays)";
  std::printf("threads: %d per rank%s (OpenMP runtime %s), huge pages: %s\n", omp_threads(), how.c_str(),
              RHEODEM_OPENMP_RUNTIME_NAME, huge_pages_state().c_str());
  // mpirun binds each rank to one core unless told otherwise: its threads would then share it.
  const std::size_t cpus = allowed_cpus().size();
  if (cpus > 0 && cpus < static_cast<std::size_t>(omp_threads()))
    std::fprintf(stderr,
                 "rheodem: warning: %d threads per rank, but this process may run on only %zu CPU(s), which its "
                 "threads then share; under mpirun give each rank its cores (mpirun --map-by slot:PE=%d, or "
                 "--bind-to none), or set OMP_NUM_THREADS=%zu\n",
                 omp_threads(), cpus, omp_threads(), cpus);
}


void print_steady(const SimpleShearResult& r) {
  const SteadyState& s = r.steady;
  std::printf("steady state %s (%s), window strain %.3g..%.3g, %zu samples\n", s.reached ? "reached" : "NOT reached",
              s.reason.c_str(), s.window_start_strain, s.window_end_strain, s.mu.samples);
  std::printf("  I   = %.5g +- %.2g\n  p*  = %.5g +- %.2g\n  mu  = %.5g +- %.2g  (tau/sigma_yy = %.5g +- %.2g)\n"
              "  phi = %.5g +- %.2g\n  C   = %.5g +- %.2g  (without rattlers %.5g +- %.2g, rattlers %.3g)\n",
              s.I.mean, s.I.error, s.p_star.mean, s.p_star.error, s.mu.mean, s.mu.error, s.mu_yy.mean, s.mu_yy.error,
              s.phi.mean, s.phi.error, s.C.mean, s.C.error, s.C_no_rattlers.mean, s.C_no_rattlers.error,
              s.rattler_fraction.mean);
  std::printf("  steady from strain %.3g on (first window of the same length that passes)\n", s.onset_strain);
  std::printf("  stopped by: %s\n", r.stopped_by.c_str());
  std::printf("cost: preparation %ld steps %.1f s, shear %ld steps %.1f s\n", r.preparation_steps,
              r.preparation_seconds, r.shear_steps, r.shear_seconds);
}

// The checkpoint to continue from: --restart FILE, or with --resume the newest valid one beside
// the output (none: a fresh run). Read and checked before any output is touched.
RunOptions restart_options(const std::string& output_file, const std::string& config_toml, const std::string& restart,
                           bool resume, const MpiSession& mpi) {
  RunOptions o;
  o.comm = MPI_COMM_WORLD;
  o.config_toml = config_toml;
  o.restart_file = resume && restart.empty() ? newest_valid_checkpoint(output_file, MPI_COMM_WORLD) : restart;
  if (o.restart_file.empty()) return o;
  o.restart = std::make_shared<CheckpointData>(read_checkpoint(o.restart_file, MPI_COMM_WORLD));
  check_restart_config(o.restart->config_toml, config_toml, o.restart_file);
  if (mpi.rank() == 0)
    std::printf("restart from %s (step %ld, written by %d rank(s) or thread domains, %d thread(s) each)\n",
                o.restart_file.c_str(), o.restart->step, o.restart->ranks, o.restart->threads);
  return o;
}

// A restarted run writes a new output file (time series replayed from the checkpoint); the
// earlier one, with its snapshots, is kept as OUT.before_step_<N>.h5.
void keep_earlier_output(const std::string& out, long step, const MpiSession& mpi) {
  namespace fs = std::filesystem;
  if (mpi.rank() == 0 && fs::exists(out)) {
    std::string stem = out.ends_with(".h5") ? out.substr(0, out.size() - 3) : out;
    const std::string kept = stem + ".before_step_" + std::to_string(step) + ".h5";
    fs::rename(out, kept);
    std::printf("earlier output kept as %s\n", kept.c_str());
  }
  MPI_Barrier(MPI_COMM_WORLD);
}

void print_split_bottom(const SplitBottomResult& r) {
  std::printf("split bottom: N = %lld grains + %lld wall particles (%ld at the end), H target %.4g m, settled %.4g m\n",
              static_cast<long long>(r.grains), static_cast<long long>(r.wall_particles), r.final_count,
              r.target_height, r.settled_height);
  std::printf("  band (erf fit of omega/Omega):\n");
  for (const BandFit& b : r.bands)
    if (b.ok) std::printf("    z = %.4g m: R_c = %.4g +- %.2g m, W = %.3g +- %.2g m\n", b.z, b.centre, b.centre_err, b.width, b.width_err);
  std::printf("  surface (z = %.4g): R_c = %.4g +- %.2g, W = %.3g +- %.2g; mid-height (z = %.4g): R_c = %.4g +- %.2g, W = %.3g +- %.2g\n",
              r.surface.z, r.surface.centre, r.surface.centre_err, r.surface.width, r.surface.width_err, r.mid_height.z,
              r.mid_height.centre, r.mid_height.centre_err, r.mid_height.width, r.mid_height.width_err);
  std::printf("  band centre (local):\n");
  for (const LocalRheology& L : r.local)
    if (L.cells) std::printf("    z = %.4g m: I = %.3g, p* = %.3g, phi = %.3g, mu = %.3g, C = %.3g (%d cells)\n", L.z, L.I, L.p_star, L.phi, L.mu, L.C, L.cells);
  std::printf("cost: fill %ld steps %.1f s, rotation %ld steps %.1f s, %.3g particle-steps/s\n", r.fill_steps,
              r.fill_seconds, r.rotation_steps, r.rotation_seconds, r.particle_steps_per_second);
}

int run_split_bottom_command(Config& cfg, bool check_only, const std::string& restart, bool resume,
                             const MpiSession& mpi) {
  const SplitBottomConfig scene = read_split_bottom_config(cfg);
  if (mpi.rank() == 0) std::cout << describe(scene) << std::flush;
  if (check_only) {
    if (mpi.rank() == 0) std::cout << "\n# resolved config\n" << cfg.resolved_toml() << "\n";
    return 0;
  }
  Domain domain = scene_domain(scene.common, mpi);
  const bool domains = threads_as_domains(scene.common, mpi.size());
  if (mpi.rank() == 0 && domain.parallel())
    std::printf("domain decomposition: %d x %d x %d ranks\n", domain.dims()[0], domain.dims()[1], domain.dims()[2]);
  if (domains) {
    check_grid(scene.common, omp_threads(), "thread domains (OMP_NUM_THREADS)");
    print_team_grid(scene.common);
  }
  if (mpi.rank() == 0) print_threads(domains);
  const RunOptions options = restart_options(scene.output_file, cfg.resolved_toml(), restart, resume, mpi);
  if (options.restart) keep_earlier_output(scene.output_file, options.restart->step, mpi);
  if (scene.common.checkpoint.on_signal) install_checkpoint_signal_handlers();
  auto file = std::make_shared<RunFile>(scene.output_file, MPI_COMM_WORLD, cfg.resolved_toml(),
                                        build_info(mpi.size(), scene.common, domains));
  const SplitBottomResult r =
      domains ? run_on_thread_team<SplitBottomResult>(scene.common, file, options,
                                                      [&](Domain d, std::shared_ptr<RunFile> f, const RunOptions& o) {
                                                        return run_split_bottom(scene, f, d, o);
                                                      })
              : run_split_bottom(scene, file, domain, options);
  if (r.interrupted) return kExitCheckpointedOnSignal;
  if (mpi.rank() == 0) {
    print_split_bottom(r);
    std::printf("output: %s\n", file->path().c_str());
  }
  return 0;
}

int run_command(const std::string& config_path, const std::vector<std::string>& sets, const std::string& out,
                bool check_only, const std::string& restart, bool resume, const MpiSession& mpi) {
  std::vector<std::string> overrides = sets;
  if (!out.empty()) overrides.push_back("output.file=\"" + out + "\"");
  Config cfg = Config::from_file(config_path, overrides);
  // scene.type picks the scene's reader and driver.
  if (KeyReader(cfg, scene_keys()).choice("scene.type") == "split_bottom")
    return run_split_bottom_command(cfg, check_only, restart, resume, mpi);
  const SceneConfig scene = read_scene_config(cfg);
  if (mpi.rank() == 0) std::cout << describe(scene) << std::flush;
  if (mpi.rank() == 0)
    for (const auto& w : scene.warnings) std::fprintf(stderr, "rheodem: warning: %s\n", w.c_str());
  if (check_only) {
    if (mpi.rank() == 0) std::cout << "\n# resolved config\n" << cfg.resolved_toml() << "\n";
    return 0;
  }
  Domain domain = scene_domain(scene, mpi);
  const bool domains = threads_as_domains(scene, mpi.size());
  if (mpi.rank() == 0 && domain.parallel())
    std::printf("domain decomposition: %d x %d x %d ranks\n", domain.dims()[0], domain.dims()[1], domain.dims()[2]);
  if (domains) {
    check_grid(scene, omp_threads(), "thread domains (OMP_NUM_THREADS)");
    print_team_grid(scene);
  }
  if (mpi.rank() == 0) print_threads(domains);
  const RunOptions options = restart_options(scene.output_file, cfg.resolved_toml(), restart, resume, mpi);
  if (options.restart) keep_earlier_output(scene.output_file, options.restart->step, mpi);
  if (scene.checkpoint.on_signal) install_checkpoint_signal_handlers();
  auto file = std::make_shared<RunFile>(scene.output_file, MPI_COMM_WORLD, cfg.resolved_toml(),
                                        build_info(mpi.size(), scene, domains));
  const SimpleShearResult r =
      domains ? run_on_thread_team<SimpleShearResult>(scene, file, options,
                                                      [&](Domain d, std::shared_ptr<RunFile> f, const RunOptions& o) {
                                                        return run_simple_shear(scene, f, d, o);
                                                      })
              : run_simple_shear(scene, file, domain, options);
  if (r.interrupted) return kExitCheckpointedOnSignal;
  if (mpi.rank() == 0) {
    print_steady(r);
    std::printf("output: %s (ParaView: %s)\n", file->path().c_str(), file->xdmf_path().c_str());
  }
  return 0;
}

// Post-processing CG: the [cg.NAME] tables of CONFIG over the snapshots of RUN.h5.
int cg_command(const std::string& run_path, const std::string& config_path, const std::vector<std::string>& sets,
               std::string out, const MpiSession& mpi) {
  Config cfg = Config::from_file(config_path, sets);
  const SceneConfig scene = read_scene_config(cfg);
  if (out.empty()) {
    out = run_path;
    if (out.size() > 3 && out.substr(out.size() - 3) == ".h5") out.resize(out.size() - 3);
    out += "_cg.h5";
  }
  if (out == run_path) throw ConfigError("cg: the output file must differ from the run file '" + run_path + "'");
  Domain domain = scene_domain(scene, mpi);
  const cg::PostprocessResult r =
      cg::postprocess(run_path, scene, out, cfg.resolved_toml(), build_info(mpi.size(), scene, false), MPI_COMM_WORLD, domain);
  if (mpi.rank() == 0)
    std::printf("cg: %ld snapshots of %s, %ld samples over %zu definition(s) -> %s\n", r.snapshots_read,
                run_path.c_str(), r.samples, scene.cg.size(), out.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  reexec_with_huge_pages(argv);  // first: glibc reads its setting only at program start
  keep_freed_memory();
  MpiSession mpi(argc, argv);
  CLI::App app{"rheodem: steady-state rheology of dense granular flow (DEM)"};
  app.set_version_flag("--version", std::string("rheodem ") + RHEODEM_VERSION + " (" + RHEODEM_GIT + ")");
  app.require_subcommand(1);

  std::string config_path, out;
  std::vector<std::string> sets;
  auto add_common = [&](CLI::App* sub) {
    sub->add_option("CONFIG", config_path, "scene config (TOML)")->required()->check(CLI::ExistingFile);
    sub->add_option("--set", sets, "override a config value: key=value (TOML value syntax), repeatable");
  };
  CLI::App* run = app.add_subcommand("run", "run a scene and write its HDF5 (+ XDMF) output");
  add_common(run);
  run->add_option("-o,--output", out, "output file (overrides output.file)");
  std::string restart;
  bool resume = false;
  run->add_option("--restart", restart, "continue from this checkpoint (OUT.ckpt.<step>.h5)")->check(CLI::ExistingFile);
  run->add_flag("--resume", resume, "continue from the newest valid checkpoint beside the output, if any");
  CLI::App* check = app.add_subcommand("check", "validate a config and print the resolved values and derived parameters");
  add_common(check);

  // Sweeps: plan prints the runs, status lists their states, collect gathers the finished ones.
  CLI::App* sweep = app.add_subcommand("sweep", "plan, check and collect a sweep of runs (see docs/sweeps.md)");
  sweep->require_subcommand(1);
  std::string sweep_file, table_h5, table_csv;
  SweepPlanOptions plan_options;
  bool require_complete = false;
  auto add_sweep_file = [&](CLI::App* sub) {
    sub->add_option("SWEEP", sweep_file, "sweep file (TOML)")->required()->check(CLI::ExistingFile);
    sub->add_option("--out-dir", plan_options.output_dir, "directory of the run files (overrides sweep.output_dir)");
    sub->add_option("--table", plan_options.table, "the table of finished rows, CSV (overrides sweep.table)");
  };
  CLI::App* plan = sweep->add_subcommand("plan", "print the run command of every point (and the cost estimate)");
  add_sweep_file(plan);
  plan->add_option("--exe", plan_options.exe, "program the commands start with (default: rheodem)");
  plan->add_flag("--pending", plan_options.pending_only, "only points that are not finished");
  plan->add_option("--point", plan_options.point, "print only the command of point K (0-based), e.g. $SLURM_ARRAY_TASK_ID")
      ->check(CLI::NonNegativeNumber);
  plan->add_flag("--count", plan_options.count, "print the number of points only");
  plan->add_flag("--tsv", plan_options.tsv, "runner format: INDEX, NAME, RUN_FILE, FAILURE_MARKER, COMMAND per line (tabs)");
  plan->add_option("--seconds-per-particle-step", plan_options.seconds_per_particle_step,
                   "single-core cost for the estimate (default 2.4e-7, measured)")->check(CLI::PositiveNumber);
  CLI::App* status = sweep->add_subcommand("status", "list each point as finished, failed or missing");
  add_sweep_file(status);
  CLI::App* collect = sweep->add_subcommand("collect", "gather the finished points into one table (HDF5, CSV)");
  add_sweep_file(collect);
  collect->add_option("-o,--output", table_h5, "table file (HDF5)")->required();
  collect->add_option("--csv", table_csv, "also write the table as CSV");
  collect->add_flag("--require-complete", require_complete, "exit with 3 if any point is missing or failed");
  CLI::App* record = sweep->add_subcommand("record", "write the finished points' rows into the sweep's table");
  add_sweep_file(record);
  long record_point = -1;
  record->add_option("--point", record_point, "only point K (0-based)")->check(CLI::NonNegativeNumber);

  CLI::App* fit = app.add_subcommand("fit", "fit mu(I,p*), phi(I,p*), C(I,p*) to a sweep table (CSV or HDF5)");
  std::string fit_table, fit_h5, fit_json;
  double I_max = 0.5, p_star_max = 0.1;
  fit->add_option("TABLE", fit_table, "table from rheodem sweep collect")->required()->check(CLI::ExistingFile);
  fit->add_option("-o,--output", fit_h5, "fit results (HDF5; default TABLE_fit.h5)");
  fit->add_option("--json", fit_json, "also write the fit results as JSON");
  fit->add_option("--I-max", I_max, "fit only points with I below this (<= 0.5)");
  fit->add_option("--p-star-max", p_star_max, "fit only points with p* below this (<= 0.1)");
  std::string run_path;
  CLI::App* cg = app.add_subcommand("cg", "coarse-grain the snapshots of a run file with the [cg.NAME] tables of CONFIG");
  cg->add_option("RUN", run_path, "run file (HDF5) with snapshots")->required()->check(CLI::ExistingFile);
  add_common(cg);
  cg->add_option("-o,--output", out, "output file (default: RUN with _cg.h5)");

  CLI::App* keys = app.add_subcommand("keys", "print every config key (type, default, allowed, unit, meaning) as Markdown");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : 2;
  }
  try {
    if (keys->parsed()) {
      if (mpi.rank() == 0)
        std::cout << keys_markdown({&scene_keys(), &checkpoint_keys(), &simple_shear_keys(), &cg::cg_keys(),
                                    &split_bottom_keys()});
      return 0;
    }
    if (fit->parsed()) return mpi.rank() == 0 ? fit_command(fit_table, fit_h5, fit_json, I_max, p_star_max) : 0;
    if (sweep->parsed()) {
      if (mpi.rank() != 0) return 0;
      if (plan->parsed()) return sweep_plan(sweep_file, plan_options);
      if (status->parsed()) return sweep_status(sweep_file, plan_options.output_dir, plan_options.table);
      if (record->parsed()) return sweep_record(sweep_file, plan_options.output_dir, plan_options.table, record_point);
      return sweep_collect(sweep_file, plan_options.output_dir, table_h5, table_csv, require_complete, plan_options.table);
    }
    if (cg->parsed()) return cg_command(run_path, config_path, sets, out, mpi);
    return run_command(config_path, sets, out, check->parsed(), restart, resume, mpi);
  } catch (const ConfigError& e) {
    if (mpi.rank() == 0) std::fprintf(stderr, "rheodem: config error: %s\n", e.what());
    return 2;
  } catch (const CheckpointError& e) {
    if (mpi.rank() == 0) std::fprintf(stderr, "rheodem: checkpoint error: %s\n", e.what());
    return 2;
  } catch (const InvariantError& e) {
    std::fprintf(stderr, "rheodem: run stopped: %s\n", e.what());
    return kExitInvariantViolated;
  } catch (const std::exception& e) {
    if (mpi.rank() == 0) std::fprintf(stderr, "rheodem: error: %s\n", e.what());
    return 1;
  }
}
