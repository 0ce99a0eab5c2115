// rheodem: command-line entry point.
//   rheodem run CONFIG [--set key=value ...] [-o OUT.h5]
//   rheodem check CONFIG [--set ...]      validate and print the resolved config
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

#include "analysis/run_file.hpp"
#include "cases/simple_shear/simple_shear.hpp"
#include "cases/split_bottom/split_bottom.hpp"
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

int run_split_bottom_command(Config& cfg, bool check_only, const MpiSession& mpi) {
  const SplitBottomConfig scene = read_split_bottom_config(cfg);
  if (mpi.rank() == 0) std::cout << describe(scene) << std::flush;
  if (check_only) {
    if (mpi.rank() == 0) std::cout << "\n# resolved config\n" << cfg.resolved_toml() << "\n";
    return 0;
  }
  Domain domain = mpi.size() > 1 ? Domain(MPI_COMM_WORLD, scene.common.ranks) : Domain{};
  if (mpi.rank() == 0 && domain.parallel())
    std::printf("domain decomposition: %d x %d x %d ranks\n", domain.dims()[0], domain.dims()[1], domain.dims()[2]);
  auto file = std::make_shared<RunFile>(scene.output_file, MPI_COMM_WORLD, cfg.resolved_toml(), build_info(mpi.size()));
  const SplitBottomResult r = run_split_bottom(scene, file, domain);
  if (mpi.rank() == 0) {
    print_split_bottom(r);
    std::printf("output: %s\n", file->path().c_str());
  }
  return 0;
}

int run_command(const std::string& config_path, const std::vector<std::string>& sets, const std::string& out,
                bool check_only, const MpiSession& mpi) {
  std::vector<std::string> overrides = sets;
  if (!out.empty()) overrides.push_back("output.file=\"" + out + "\"");
  Config cfg = Config::from_file(config_path, overrides);
  // scene.type picks the scene's reader and driver.
  if (cfg.get_choice("scene.type", "simple_shear", {"simple_shear", "split_bottom"}) == "split_bottom")
    return run_split_bottom_command(cfg, check_only, mpi);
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

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : 2;
  }
  try {
    return run_command(config_path, sets, out, check->parsed(), mpi);
  } catch (const ConfigError& e) {
    if (mpi.rank() == 0) std::fprintf(stderr, "rheodem: config error: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    if (mpi.rank() == 0) std::fprintf(stderr, "rheodem: error: %s\n", e.what());
    return 1;
  }
}
