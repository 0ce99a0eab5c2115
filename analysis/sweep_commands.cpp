#include "analysis/sweep_commands.hpp"

#include <cstdio>
#include <stdexcept>

#include "analysis/rheology_fit.hpp"
#include "analysis/sweep.hpp"
#include "analysis/sweep_table.hpp"
#include "core/config.hpp"

namespace rheodem {

namespace {

void print_tsv(std::size_t index, const SweepPoint& p, const std::string& exe) {
  std::printf("%zu\t%s\t%s\t%s\t%s\n", index, p.name.c_str(), p.run_file.c_str(), failure_marker(p).c_str(),
              run_command_line(p, exe).c_str());
}

}  // namespace

int sweep_plan(const std::string& sweep_file, const SweepPlanOptions& o) {
  const Sweep sw = read_sweep(sweep_file, o.output_dir);
  if (o.count) {
    std::printf("%zu\n", sw.points.size());
    return 0;
  }
  if (o.point >= 0) {
    if (o.point >= static_cast<long>(sw.points.size()))
      throw ConfigError("--point " + std::to_string(o.point) + " is out of range: the sweep has points 0.." +
                        std::to_string(sw.points.size() - 1));
    if (o.pending_only && point_state(sw.points[o.point]) == PointState::finished) return 0;
    if (o.tsv) print_tsv(o.point, sw.points[o.point], o.exe);
    else std::printf("%s\n", run_command_line(sw.points[o.point], o.exe).c_str());
    return 0;
  }
  if (o.tsv) {
    for (std::size_t i = 0; i < sw.points.size(); ++i)
      if (!o.pending_only || point_state(sw.points[i]) != PointState::finished) print_tsv(i, sw.points[i], o.exe);
    return 0;
  }
  double total = 0;
  for (const SweepPoint& p : sw.points) total += estimated_core_seconds(p, o.seconds_per_particle_step);
  std::printf("# sweep %s (%s): %zu points, run files in %s\n", sw.name.c_str(), sw.source.c_str(), sw.points.size(),
              sw.output_dir.c_str());
  std::printf("# estimated cost %.3g core-hours at %.3g s per particle-step (one core per run)\n", total / 3600,
              o.seconds_per_particle_step);
  for (const SweepPoint& p : sw.points) {
    const PointState state = point_state(p);
    if (o.pending_only && state == PointState::finished) continue;
    std::printf("# %s: %s, N %lld, gammadot %.4g, %.3g shear steps, ~%.0f core-s\n", p.name.c_str(), to_string(state),
                p.particles, p.shear_rate, p.steps, estimated_core_seconds(p, o.seconds_per_particle_step));
    std::printf("%s\n", run_command_line(p, o.exe).c_str());
  }
  return 0;
}

int sweep_status(const std::string& sweep_file, const std::string& output_dir) {
  const Sweep sw = read_sweep(sweep_file, output_dir);
  int counts[3] = {0, 0, 0};
  for (const SweepPoint& p : sw.points) {
    const PointState s = point_state(p);
    ++counts[static_cast<int>(s)];
    std::printf("%-28s %s\n", p.name.c_str(), to_string(s));
  }
  std::printf("%zu points: %d finished, %d failed, %d missing\n", sw.points.size(), counts[0], counts[1], counts[2]);
  return 0;
}

int sweep_collect(const std::string& sweep_file, const std::string& output_dir, const std::string& h5,
                  const std::string& csv, bool require_complete) {
  const Sweep sw = read_sweep(sweep_file, output_dir);
  const SweepTable t = collect_sweep(sw);
  write_table_hdf5(t, h5, sw.name);
  if (!csv.empty()) write_table_csv(t, csv);
  std::printf("collected %zu of %zu points into %s%s%s\n", t.rows(), sw.points.size(), h5.c_str(),
              csv.empty() ? "" : " and ", csv.c_str());
  for (const auto& n : t.failed) std::printf("failed: %s (see %s/%s.log)\n", n.c_str(), sw.output_dir.c_str(), n.c_str());
  for (const auto& n : t.missing) std::printf("missing: %s\n", n.c_str());
  const std::size_t unreached = [&] {
    std::size_t k = 0;
    for (double r : t.column("reached")) k += r == 0;
    return k;
  }();
  if (unreached) std::printf("warning: %zu point(s) did not pass the steady-state test (column reached = 0)\n", unreached);
  return require_complete && (t.failed.size() + t.missing.size()) > 0 ? 3 : 0;
}

int fit_command(const std::string& table, const std::string& h5, const std::string& json, double I_max,
                double p_star_max) {
  if (!(I_max > 0 && I_max <= 0.5))
    throw ConfigError("--I-max = " + format_number(I_max) + " is out of range: allowed (0, 0.5] (the models hold for I < 0.5)");
  if (!(p_star_max > 0 && p_star_max <= 0.1))
    throw ConfigError("--p-star-max = " + format_number(p_star_max) + " is out of range: allowed (0, 0.1] (the models hold for p* < 0.1)");
  const FitCuts cuts{I_max, p_star_max};
  std::vector<std::string> skipped;
  const std::vector<ModelFit> fits = fit_all(read_table(table), cuts, &skipped);
  for (const auto& why : skipped) std::printf("skipped: %s\n", why.c_str());
  if (fits.empty()) throw std::runtime_error("no model could be fitted to '" + table + "'");
  std::printf("fits over I < %g, p* < %g; residuals normalised by the data\n%s", I_max, p_star_max,
              describe_fits(fits).c_str());
  std::string out = h5;
  if (out.empty()) out = (table.size() > 4 ? table.substr(0, table.rfind('.')) : table) + "_fit.h5";
  write_fits_hdf5(fits, cuts, out);
  if (!json.empty()) write_fits_json(fits, cuts, table, json);
  std::printf("written: %s%s%s\n", out.c_str(), json.empty() ? "" : ", ", json.c_str());
  return 0;
}

}  // namespace rheodem
