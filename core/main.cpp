// rheodem: command-line entry point.
//   rheodem run CONFIG [--set key=value ...] [-o OUT.h5]
//   rheodem check CONFIG [--set ...]      validate and print the resolved config
//   rheodem cg RUN.h5 CONFIG [--set ...] [-o OUT.h5]   coarse-grain stored snapshots
//   rheodem --help | --version
#include <mpi.h>
#ifdef _OPENMP
#include <omp.h>
#endif

#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>

#include <CLI/CLI.hpp>

#include "analysis/cg_post.hpp"
#include "analysis/run_file.hpp"
#include "cases/simple_shear/simple_shear.hpp"
#include "core/config.hpp"
#include "core/scene_config.hpp"

namespace {

using namespace rheodem;

struct MpiSession {
  MpiSession(int& argc, char**& argv) { MPI_Init(&argc, &argv); }
  ~MpiSession() { MPI_Finalize(); }
  int rank() const { int r; MPI_Comm_rank(MPI_COMM_WORLD, &r); return r; }
  int size() const { int r; MPI_Comm_size(MPI_COMM_WORLD, &r); return r; }
};

std::map<std::string, std::string> build_info(int ranks) {
  int threads = 1;
#ifdef _OPENMP
  threads = omp_get_max_threads();
#endif
  return {{"version", RHEODEM_VERSION}, {"git", RHEODEM_GIT}, {"compiler", __VERSION__},
          {"mpi_ranks", std::to_string(ranks)}, {"omp_threads", std::to_string(threads)}};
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
  std::printf("cost: preparation %ld steps %.1f s, shear %ld steps %.1f s\n", r.preparation_steps,
              r.preparation_seconds, r.shear_steps, r.shear_seconds);
}

int run_command(const std::string& config_path, const std::vector<std::string>& sets, const std::string& out,
                bool check_only, const MpiSession& mpi) {
  std::vector<std::string> overrides = sets;
  if (!out.empty()) overrides.push_back("output.file=\"" + out + "\"");
  Config cfg = Config::from_file(config_path, overrides);
  const SceneConfig scene = read_scene_config(cfg);
  if (mpi.rank() == 0) std::cout << describe(scene) << std::flush;
  if (check_only) {
    if (mpi.rank() == 0) std::cout << "\n# resolved config\n" << cfg.resolved_toml() << "\n";
    return 0;
  }
  Domain domain = mpi.size() > 1 ? Domain(MPI_COMM_WORLD, scene.ranks) : Domain{};
  if (mpi.rank() == 0 && domain.parallel())
    std::printf("domain decomposition: %d x %d x %d ranks\n", domain.dims()[0], domain.dims()[1], domain.dims()[2]);
  auto file = std::make_shared<RunFile>(scene.output_file, MPI_COMM_WORLD, cfg.resolved_toml(), build_info(mpi.size()));
  const SimpleShearResult r = run_simple_shear(scene, file, domain);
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
  Domain domain = mpi.size() > 1 ? Domain(MPI_COMM_WORLD, scene.ranks) : Domain{};
  const cg::PostprocessResult r =
      cg::postprocess(run_path, scene, out, cfg.resolved_toml(), build_info(mpi.size()), MPI_COMM_WORLD, domain);
  if (mpi.rank() == 0)
    std::printf("cg: %ld snapshots of %s, %ld samples over %zu definition(s) -> %s\n", r.snapshots_read,
                run_path.c_str(), r.samples, scene.cg.size(), out.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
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
  CLI::App* check = app.add_subcommand("check", "validate a config and print the resolved values and derived parameters");
  add_common(check);

  std::string run_path;
  CLI::App* cg = app.add_subcommand("cg", "coarse-grain the snapshots of a run file with the [cg.NAME] tables of CONFIG");
  cg->add_option("RUN", run_path, "run file (HDF5) with snapshots")->required()->check(CLI::ExistingFile);
  add_common(cg);
  cg->add_option("-o,--output", out, "output file (default: RUN with _cg.h5)");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : 2;
  }
  try {
    if (cg->parsed()) return cg_command(run_path, config_path, sets, out, mpi);
    return run_command(config_path, sets, out, check->parsed(), mpi);
  } catch (const ConfigError& e) {
    if (mpi.rank() == 0) std::fprintf(stderr, "rheodem: config error: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    if (mpi.rank() == 0) std::fprintf(stderr, "rheodem: error: %s\n", e.what());
    return 1;
  }
}
