#include "sweeps/sweep_commands.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <optional>
#include <set>
#include <stdexcept>

#include "sweeps/rheology_fit.hpp"
#include "sweeps/sweep.hpp"
#include "sweeps/sweep_table.hpp"
#include "core/config.hpp"

namespace rheodem {

namespace {

// The strain a point is expected to run. Without targets: run.strain. With targets: relative
// standard errors of block averages fall as 1/sqrt(S N) over a window of S strain and N
// particles, so the nearest row of the reference table (same variant if it has one, nearest in
// log I and log p*) gives the window that meets every target, capped at run.strain.
struct StrainEstimate {
  double strain = 0;
  std::string basis;
};

StrainEstimate expected_strain(const SweepPoint& p, const SweepTable* ref) {
  if (!p.has_targets()) return {p.strain, "fixed strain"};
  if (!ref || ref->rows() == 0) return {p.strain, "cap (no reference table)"};
  bool same_variant = false;
  for (const auto& v : ref->variant) same_variant |= v == p.variant;
  const auto& I = ref->column("I");
  const auto& ps = ref->column("p_star");
  std::size_t best = ref->rows();
  double best_d = INFINITY;
  for (std::size_t r = 0; r < ref->rows(); ++r) {
    if (same_variant && ref->variant[r] != p.variant) continue;
    const double d = std::hypot(std::log10(I[r] / p.inertial_number), std::log10(ps[r] / p.p_star));
    if (d < best_d) best_d = d, best = r;
  }
  const double S_ref = ref->column("strain_averaged")[best], N_ref = ref->column("N")[best];
  double window = p.window_strain;
  for (auto [q, target] : {std::pair{"mu", p.target_mu}, {"phi", p.target_phi}, {"C", p.target_C}}) {
    if (target <= 0) continue;
    const double rel = ref->column(std::string(q) + "_err")[best] / std::abs(ref->column(q)[best]);
    window = std::max(window, S_ref * N_ref / static_cast<double>(p.particles) * (rel / target) * (rel / target));
  }
  const double strain = std::min(p.strain, p.min_strain + window);
  return {strain, (strain < p.strain ? "targets, errors of " : "cap, errors of ") + ref->point[best]};
}

bool done(PointState s) { return s == PointState::finished || s == PointState::in_table; }

// An exclusive lock on a file beside the table, held while the table is read, merged and replaced.
class TableLock {
 public:
  explicit TableLock(const std::string& path) : fd_(::open(path.c_str(), O_CREAT | O_RDWR, 0644)) {
    if (fd_ < 0 || ::flock(fd_, LOCK_EX) != 0) throw std::runtime_error("cannot lock '" + path + "'");
  }
  ~TableLock() { ::close(fd_); }
  TableLock(const TableLock&) = delete;
  TableLock& operator=(const TableLock&) = delete;

 private:
  int fd_;
};

// The table's rows of other sweeps first, as they were, then this sweep's in point order: two
// machines that record different points then change different lines of the committed table,
// which git merges line by line.
SweepTable in_sweep_order(const SweepTable& t, const Sweep& sw) {
  std::vector<std::size_t> order;
  std::map<std::string, std::size_t> row_of_point;
  for (std::size_t r = 0; r < t.rows(); ++r) row_of_point[t.point[r]] = r;
  std::set<std::string> in_sweep;
  for (const SweepPoint& p : sw.points) in_sweep.insert(p.name);
  for (std::size_t r = 0; r < t.rows(); ++r)
    if (!in_sweep.count(t.point[r])) order.push_back(r);
  for (const SweepPoint& p : sw.points)
    if (auto it = row_of_point.find(p.name); it != row_of_point.end()) order.push_back(it->second);
  SweepTable out = t;
  for (std::size_t k = 0; k < order.size(); ++k) {
    out.variant[k] = t.variant[order[k]];
    out.point[k] = t.point[order[k]];
    for (std::size_t c = 0; c < t.columns.size(); ++c) out.columns[c][k] = t.columns[c][order[k]];
  }
  return out;
}

void print_tsv(std::size_t index, const SweepPoint& p, const std::string& exe) {
  std::printf("%zu\t%s\t%s\t%s\t%s\n", index, p.name.c_str(), p.run_file.c_str(), failure_marker(p).c_str(),
              run_command_line(p, exe).c_str());
}

}  // namespace

int sweep_plan(const std::string& sweep_file, const SweepPlanOptions& o) {
  const Sweep sw = read_sweep(sweep_file, o.output_dir, o.table);
  if (o.count) {
    std::printf("%zu\n", sw.points.size());
    return 0;
  }
  if (o.point >= 0) {
    if (o.point >= static_cast<long>(sw.points.size()))
      throw ConfigError("--point " + std::to_string(o.point) + " is out of range: the sweep has points 0.." +
                        std::to_string(sw.points.size() - 1));
    if (o.pending_only && done(point_state(sw.points[o.point]))) return 0;
    if (o.tsv) print_tsv(o.point, sw.points[o.point], o.exe);
    else std::printf("%s\n", run_command_line(sw.points[o.point], o.exe).c_str());
    return 0;
  }
  if (o.tsv) {
    for (std::size_t i = 0; i < sw.points.size(); ++i)
      if (!o.pending_only || !done(point_state(sw.points[i]))) print_tsv(i, sw.points[i], o.exe);
    return 0;
  }
  std::optional<SweepTable> reference;
  if (!sw.table.empty() && std::filesystem::exists(sw.table)) reference = read_table(sw.table);
  double cap = 0, expected = 0, pending = 0;
  std::vector<StrainEstimate> est;
  for (const SweepPoint& p : sw.points) {
    est.push_back(expected_strain(p, reference ? &*reference : nullptr));
    cap += estimated_core_seconds(p, o.seconds_per_particle_step);
    const double e = estimated_core_seconds(p, o.seconds_per_particle_step, est.back().strain);
    expected += e;
    if (!done(point_state(p))) pending += e;
  }
  std::printf("# sweep %s (%s): %zu points, run files in %s%s%s\n", sw.name.c_str(), sw.source.c_str(), sw.points.size(),
              sw.output_dir.c_str(), sw.table.empty() ? "" : ", table ", sw.table.c_str());
  std::printf("# estimated cost %.3g core-hours at %.3g s per particle-step (one core per run)\n", expected / 3600,
              o.seconds_per_particle_step);
  std::printf("# at the strain cap %.3g core-hours; points not yet finished or in the table %.3g core-hours\n", cap / 3600,
              pending / 3600);
  for (std::size_t i = 0; i < sw.points.size(); ++i) {
    const SweepPoint& p = sw.points[i];
    const PointState state = point_state(p);
    if (o.pending_only && done(state)) continue;
    std::printf("# %s: %s, N %lld, gammadot %.4g, I %.3g, strain %.3g (%s; cap %.3g), %.3g shear steps, ~%.0f core-s\n",
                p.name.c_str(), to_string(state), p.particles, p.shear_rate, p.inertial_number, est[i].strain,
                est[i].basis.c_str(), p.strain, p.steps * est[i].strain / p.strain,
                estimated_core_seconds(p, o.seconds_per_particle_step, est[i].strain));
    std::printf("%s\n", run_command_line(p, o.exe).c_str());
  }
  return 0;
}

int sweep_status(const std::string& sweep_file, const std::string& output_dir, const std::string& table) {
  const Sweep sw = read_sweep(sweep_file, output_dir, table);
  int counts[4] = {0, 0, 0, 0};
  for (const SweepPoint& p : sw.points) {
    const PointState s = point_state(p);
    ++counts[static_cast<int>(s)];
    std::printf("%-28s %s\n", p.name.c_str(), to_string(s));
  }
  std::printf("%zu points: %d finished, %d in table, %d failed, %d missing\n", sw.points.size(), counts[0], counts[1],
              counts[2], counts[3]);
  return 0;
}

int sweep_collect(const std::string& sweep_file, const std::string& output_dir, const std::string& h5,
                  const std::string& csv, bool require_complete, const std::string& table) {
  const Sweep sw = read_sweep(sweep_file, output_dir, table);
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

int sweep_record(const std::string& sweep_file, const std::string& output_dir, const std::string& table, long point) {
  const Sweep sw = read_sweep(sweep_file, output_dir, table);
  if (sw.table.empty()) {  // runners call record after every point, with or without a table
    std::printf("the sweep has no table (sweep.table or --table): nothing recorded\n");
    return 0;
  }
  if (point >= static_cast<long>(sw.points.size()))
    throw ConfigError("--point " + std::to_string(point) + " is out of range: the sweep has points 0.." +
                      std::to_string(sw.points.size() - 1));
  Sweep finished = sw;
  finished.points.clear();
  for (std::size_t i = 0; i < sw.points.size(); ++i)
    if ((point < 0 || static_cast<long>(i) == point) && point_state(sw.points[i]) == PointState::finished) {
      finished.points.push_back(sw.points[i]);
      finished.points.back().in_table = false;  // the run file's row replaces the table's
    }
  const SweepTable rows = collect_sweep(finished);
  const TableLock lock(sw.table + ".lock");
  // Read again under the lock: another runner may have recorded a row since read_sweep.
  const bool exists = std::filesystem::exists(sw.table);
  const SweepTable merged = in_sweep_order(exists ? merge_tables(read_table(sw.table), rows) : rows, sw);
  const std::string tmp = sw.table + ".tmp." + std::to_string(::getpid());
  write_table_csv(merged, tmp);
  std::filesystem::rename(tmp, sw.table);
  std::printf("recorded %zu row(s) in %s (%zu rows)\n", rows.rows(), sw.table.c_str(), merged.rows());
  return 0;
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
