#include "cases/split_bottom/split_bottom.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <numbers>
#include <random>
#include <stdexcept>
#include <unordered_map>

#include "analysis/series/time_series.hpp"
#include "boundaries/walls.hpp"
#include "cases/split_bottom/erf_fit.hpp"
#include "cases/split_bottom/split_bottom_checkpoint.hpp"
#include "cases/split_bottom/split_bottom_fields.hpp"
#include "core/work_clock.hpp"
#include "engine/progress.hpp"
#include "engine/simulation.hpp"

namespace rheodem {

namespace {

// Mean grain volume for diameters uniform in [d_min, d_max].
double mean_grain_volume(const ParticleInputs& p) {
  const double a = p.d_min(), b = p.d_max();
  const double mean_d3 = a == b ? a * a * a : (b * b * b * b - a * a * a * a) / (4.0 * (b - a));
  return std::numbers::pi / 6.0 * mean_d3;
}

double sector_area(const SplitBottomConfig& c) {
  return 0.5 * c.opening * (c.outer_radius * c.outer_radius - c.inner_radius * c.inner_radius);
}

Vec3 polar(double r, double phi, double z) { return {r * std::cos(phi), r * std::sin(phi), z}; }

// Spatial hash of particle centres for the overlap tests of the insertion.
class OverlapGrid {
 public:
  explicit OverlapGrid(double cell) : cell_(cell) {}
  void add(const Vec3& x, double r) {
    cells_[key(x)].push_back(static_cast<std::uint32_t>(x_.size()));
    x_.push_back(x);
    r_.push_back(r);
  }
  bool overlaps(const Vec3& x, double r) const {
    const long cx = coord(x.x), cy = coord(x.y), cz = coord(x.z);
    for (long dz = -1; dz <= 1; ++dz)
      for (long dy = -1; dy <= 1; ++dy)
        for (long dx = -1; dx <= 1; ++dx) {
          const auto it = cells_.find(pack(cx + dx, cy + dy, cz + dz));
          if (it == cells_.end()) continue;
          for (std::uint32_t o : it->second) {
            const double s = r + r_[o];
            if (norm2(x - x_[o]) < s * s) return true;
          }
        }
    return false;
  }

 private:
  long coord(double v) const { return static_cast<long>(std::floor(v / cell_)); }
  static long pack(long a, long b, long c) { return ((a + 100000) * 200003 + (b + 100000)) * 200003 + (c + 100000); }
  long key(const Vec3& x) const { return pack(coord(x.x), coord(x.y), coord(x.z)); }
  double cell_;
  std::unordered_map<long, std::vector<std::uint32_t>> cells_;
  std::vector<Vec3> x_;
  std::vector<double> r_;
};

}  // namespace

std::int64_t grains_for_height(const SplitBottomConfig& c, double height) {
  return std::max<std::int64_t>(
      1, std::llround(c.fill_volume_fraction * sector_area(c) * height / mean_grain_volume(c.common.particles)));
}

double height_for_grains(const SplitBottomConfig& c, std::int64_t count) {
  return count * mean_grain_volume(c.common.particles) / (c.fill_volume_fraction * sector_area(c));
}

PeriodicCell split_bottom_cell(const SplitBottomConfig& c, double top) {
  const double reach = c.outer_radius + c.wall_particle_diameter;
  PeriodicCell cell({reach, reach * std::sin(std::min(c.opening, 0.5 * std::numbers::pi)), top}, {false, false, false});
  cell.enable_wedge(c.opening);
  return cell;
}

Particles wall_particles(const SplitBottomConfig& c, double top) {
  Particles p;
  const double dw = c.wall_particle_diameter, rw = 0.5 * dw, rho = c.common.particles.density;
  std::int64_t id = 0;
  auto add = [&](const Vec3& x, Motion kind) {
    p.add(id++, rw, rho, x);
    attach_to_wall(p, p.size() - 1, kind);
  };
  // One ring of wall particles at radius r, height z, evenly spaced over the opening (so the
  // spacing across the periodic faces is the same), shifted by `offset` of a spacing. The count
  // is that of one tile (wall_tile, an integer fraction of the opening) times the tiles, so
  // wedges tiled alike (30 and 90 degrees with 30 degree tiles) have the same wall layer per area.
  auto ring = [&](double r, double z, double offset, Motion kind) {
    const double tile = c.wall_tile > 0 ? c.wall_tile : c.opening;
    const int n = static_cast<int>(std::lround(c.opening / tile)) *
                  std::max(1, static_cast<int>(std::floor(tile * r / dw)));
    for (int k = 0; k < n; ++k) add(polar(r, (k + offset) * c.opening / n, z), kind);
  };
  // Bottom: rings at z = 0, the inner disc fixed, the outer ring rotating; no ring straddles R_s.
  for (double r = c.inner_radius + rw; r <= c.split_radius - rw + 1e-12; r += dw) ring(r, 0, 0.5, Motion::fixed);
  for (double r = c.split_radius + rw; r <= c.outer_radius - rw + 1e-12; r += dw) ring(r, 0, 0.5, Motion::rotating);
  // Cylinders: centres on the wall surface, rows staggered by half a spacing.
  int row = 0;
  for (double z = dw; z <= top; z += dw, ++row) {
    ring(c.inner_radius, z, row % 2 ? 0.0 : 0.5, Motion::fixed);
    ring(c.outer_radius, z, row % 2 ? 0.0 : 0.5, Motion::rotating);
  }
  return p;
}

void insert_grains(Particles& p, const SplitBottomConfig& c, std::int64_t count, double z_lo, double z_hi,
                   std::uint64_t seed) {
  const ParticleInputs& in = c.common.particles;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<double> radius(count);
  for (double& r : radius) r = 0.5 * (in.d_min() + (in.d_max() - in.d_min()) * unit(rng));
  std::stable_sort(radius.begin(), radius.end(), std::greater<>());  // large ones first: hardest to place
  OverlapGrid grid(std::max(in.d_max(), c.wall_particle_diameter));
  PeriodicCell cell = split_bottom_cell(c, z_hi);
  // Existing particles, and their images across both faces (a grain must not overlap those either).
  for (std::size_t a = 0; a < p.size(); ++a)
    for (int k = -1; k <= 1; ++k) grid.add(cell.rotate(p.x[a], k), p.radius[a]);
  const double rw = 0.5 * c.wall_particle_diameter;
  std::int64_t next_id = 0;
  for (std::int64_t id : p.id) next_id = std::max(next_id, id + 1);
  for (std::int64_t n = 0; n < count; ++n) {
    const double r = radius[n];
    const double ra = c.inner_radius + rw + r, rb = c.outer_radius - rw - r;
    bool placed = false;
    for (int attempt = 0; attempt < 100000 && !placed; ++attempt) {
      const double rr = std::sqrt(ra * ra + unit(rng) * (rb * rb - ra * ra));  // uniform in area
      const Vec3 x = polar(rr, c.opening * unit(rng), z_lo + r + (z_hi - z_lo - 2 * r) * unit(rng));
      if (grid.overlaps(x, r)) continue;
      for (int k = -1; k <= 1; ++k) grid.add(cell.rotate(x, k), r);
      p.add(next_id++, r, in.density, x);
      placed = true;
    }
    if (!placed)
      throw std::runtime_error("split-bottom insertion failed to place grain " + std::to_string(n) +
                               ": lower fill.insertion_volume_fraction (now " + format_number(c.insertion_volume_fraction) + ")");
  }
}

namespace {

struct Totals {
  double kinetic = 0, mean_z = 0, grains = 0, omega_mean = 0;
};

Totals grain_totals(const Simulation& sim) {
  const Particles& p = sim.particles();
  double b[4] = {0, 0, 0, 0};
  for (std::size_t i = 0; i < p.n_owned; ++i) {
    if (motion_of(p, i) != Motion::free) continue;
    b[0] += 0.5 * p.mass[i] * norm2(p.v[i]);
    b[1] += p.x[i].z;
    b[2] += 1;
    const double r2 = p.x[i].x * p.x[i].x + p.x[i].y * p.x[i].y;
    b[3] += (p.x[i].x * p.v[i].y - p.x[i].y * p.v[i].x) / r2;
  }
  sim.domain().sum_in_place(b, 4);
  Totals t;
  t.kinetic = b[0];
  t.grains = b[2];
  t.mean_z = b[2] > 0 ? b[1] / b[2] : 0;
  t.omega_mean = b[2] > 0 ? b[3] / b[2] : 0;
  return t;
}

// The rotation phase's time series; the rows are kept for checkpoints (a restarted run writes
// them to its new output file first).
class SeriesObserver : public Observer {
 public:
  SeriesObserver(std::shared_ptr<RunFile> file, long every) : file_(std::move(file)) { interval = every; }
  double t0 = 0;  // time of the rotation start
  // The wall-torque meter of the rotation phase (its state travels with the rows' checkpoint).
  void set_torque_meter(std::shared_ptr<WallTorqueMeter> meter) { torque_ = std::move(meter); }
  void observe(const Simulation& sim) override {
    const Totals t = grain_totals(sim);
    const WallTorques w = torque_->take_mean(sim);  // mean since the previous row
    rows_.append(file_.get(), {{"time", sim.time() - t0}, {"step", static_cast<double>(sim.step_count())},
                               {"kinetic_energy", t.kinetic}, {"mean_omega", t.omega_mean},
                               {"mean_height", t.mean_z}, {"torque_fixed_walls", w.fixed},
                               {"torque_rotating_walls", w.rotating}});
  }
  void save(CheckpointExtras& x) const {
    rows_.save(x, "time_series");
    if (torque_) torque_->save(x);
  }
  // Rows only: the meter is made at the rotation start and loads its own state then.
  void load(const CheckpointExtras& x) { rows_.load(x, "time_series", file_.get()); }

 private:
  std::shared_ptr<RunFile> file_;
  std::shared_ptr<WallTorqueMeter> torque_;
  WrittenRows rows_;
};

// Settles under gravity until the grains' kinetic energy is negligible. The test runs every
// 10 ms of simulated time counted from step 0 (the start of the filling), so a run continued
// from a checkpoint tests at the same steps; `quiet` counts the passing tests in a row (kept in
// checkpoints). Returns false if `stop` ended the run early (a checkpoint was written).
bool settle(Simulation& sim, const SplitBottomConfig& c, long& quiet, const std::function<bool()>& stop) {
  const ParticleInputs& in = c.common.particles;
  const double m = sphere_mass(0.5 * in.mean_diameter, in.density);
  const double tol = c.settle_kinetic_energy * m * std::max(c.gravity, 1e-12) * in.mean_diameter;
  const long chunk = std::max<long>(1, std::lround(0.01 / c.common.dt));  // 10 ms
  const long max_steps = std::lround(c.settle_max_time / c.common.dt);
  for (;;) {
    const long step = sim.step_count();
    // A checkpoint written at a test step precedes that test: a restart there runs it first.
    if (step > 0 && step % chunk == 0) {
      const Totals t = grain_totals(sim);
      quiet = t.kinetic / std::max(1.0, t.grains) < tol ? quiet + 1 : 0;
      if (!c.quiet && sim.domain().rank() == 0)
        std::printf("  fill t = %.3f s: kinetic energy per grain / (m g d) = %.3g, H = 2<z> = %.4g m\n", sim.time(),
                    t.kinetic / std::max(1.0, t.grains) / (m * std::max(c.gravity, 1e-12) * in.mean_diameter),
                    2 * t.mean_z);
      if (quiet >= 3) return true;
    }
    if (step >= max_steps)
      throw std::runtime_error("settling did not bring the kinetic energy per grain below " +
                               format_number(c.settle_kinetic_energy) + " m g d within fill.max_time = " +
                               format_number(c.settle_max_time) + " s");
    sim.run(chunk - step % chunk, stop);
    if (stop && stop()) return false;
  }
}

std::vector<BandFit> fit_bands(const RZFields& f, double omega) {
  std::vector<BandFit> out;
  const RZGrid& g = f.grid;
  for (int k = 0; k < g.nz; ++k) {
    std::vector<double> r, y, s;
    for (int i = 0; i < g.nr; ++i) {
      const int c = g.index(i, k);
      if (f.count[c] < 0.5) continue;  // too few grains on average to say anything
      r.push_back(g.r_centre(i));
      y.push_back(f.omega[c] / omega);
      s.push_back(f.omega_err[c] / omega);
    }
    BandFit b;
    b.z = g.z_centre(k);
    if (r.size() >= 4) {
      // Start from where the profile crosses 1/2.
      double guess = r[r.size() / 2];
      for (std::size_t q = 1; q < r.size(); ++q)
        if (y[q - 1] < 0.5 && y[q] >= 0.5) { guess = 0.5 * (r[q - 1] + r[q]); break; }
      const ErfFitResult e = fit_erf_profile(r, y, s, guess, 4 * g.dr());
      b.centre = e.centre;
      b.centre_err = e.centre_err;
      b.width = e.width;
      b.width_err = e.width_err;
      b.ok = e.converged && e.width > 0 && e.centre > g.r0 && e.centre < g.r1;
    }
    out.push_back(b);
  }
  return out;
}

}  // namespace

SplitBottomSetup build_split_bottom(const SplitBottomConfig& c, Domain domain) {
  const ParticleInputs& in = c.common.particles;
  // Insertion column: the grains at insertion_volume_fraction above the floor layer.
  const double z_lo = 0.5 * c.wall_particle_diameter;
  const double z_hi = z_lo + c.count * mean_grain_volume(in) / (c.insertion_volume_fraction * sector_area(c));
  const double top = std::max(z_hi, c.fill_height + 2 * in.d_max());
  Particles p = wall_particles(c, c.fill_height + 2 * in.d_max());
  const auto n_walls = static_cast<std::int64_t>(p.size());
  insert_grains(p, c, c.count, z_lo, z_hi, c.common.seed);
  SplitBottomSetup setup{Simulation(std::move(p), split_bottom_cell(c, top), c.common.contact, c.common.dt,
                                    c.common.skin, domain),
                         make_smooth_walls(c), n_walls};
  set_up_forces(setup.sim, c, setup.walls);
  return setup;
}

std::shared_ptr<SmoothWalls> make_smooth_walls(const SplitBottomConfig& c) {
  return std::make_shared<SmoothWalls>(
      c.common.contact, std::vector<CylinderWall>{{c.inner_radius, false, 0.0}, {c.outer_radius, true, 0.0}},
      std::vector<SplitFloor>{{0.0, c.split_radius, 0.0, 0.0}});
}

void set_up_forces(Simulation& sim, const SplitBottomConfig& c, const std::shared_ptr<SmoothWalls>& walls) {
  sim.set_velocity_predictor(c.common.velocity_predictor);
  sim.set_kernel_isa(c.common.kernel);
  sim.set_gravity({0, 0, -c.gravity});
  sim.add_force_contribution(walls);
}

void start_rotation(SplitBottomSetup& setup, double omega) {
  setup.walls->cylinders()[1].omega = omega;  // the outer cylinder
  setup.walls->floors()[0].omega_outer = omega;  // and the outer bottom ring
  setup.sim.add_control(std::make_unique<PrescribedRotation>(omega));  // their rough layers
}

SplitBottomResult run_split_bottom(const SplitBottomConfig& c, std::shared_ptr<RunFile> file, Domain domain,
                                   const RunOptions& options) {
  SplitBottomResult res;
  const ParticleInputs& in = c.common.particles;
  CheckpointData* ck = options.restart.get();
  if (ck && options.comm == MPI_COMM_NULL) throw std::invalid_argument("run_split_bottom: a restart needs a communicator");
  SplitBottomProgress progress = ck ? SplitBottomProgress::load(ck->extras, options.restart_file) : SplitBottomProgress{};
  SplitBottomSetup setup = ck ? resume_split_bottom(c, *ck, domain, options.restart_file) : build_split_bottom(c, domain);
  Simulation& sim = setup.sim;
  res.wall_particles = setup.wall_particles;
  res.grains = c.count;
  res.target_height = c.fill_height;
  res.resumed_from_step = ck ? ck->step : -1;
  const bool talk = !c.quiet && domain.rank() == 0;

  // What the rotation measures, and the guard that checkpoints all of it with the phase.
  RZGrid grid{c.bins_r, c.bins_z, c.inner_radius, c.outer_radius, 0.0, c.fill_height};
  auto fields = std::make_shared<CGRZFields>(grid, c.opening, c.cg_width, in.mean_diameter, in.density,
                                             c.common.contact.normal.k1);
  auto series = std::make_shared<SeriesObserver>(file, std::max<long>(1, std::lround(c.series_interval / c.common.dt)));
  if (ck) {
    series->load(ck->extras);
    fields->load(ck->extras);
  }
  // The start of this leg of the current phase: a checkpoint counts the phase's seconds so far.
  auto leg_start = std::chrono::steady_clock::now();
  const std::shared_ptr<RunGuard> guard = split_bottom_guard(
      c, options, setup.wall_particles, [&progress, &leg_start, series, fields](CheckpointExtras& x) {
        SplitBottomProgress now = progress;
        (now.phase == "fill" ? now.fill_seconds : now.rotation_seconds) += seconds_since(leg_start);
        now.save(x);
        series->save(x);
        fields->save(x);
      });
  const auto stop = [&guard] { return guard && guard->stop_requested(); };
  auto interrupted = [&] {
    res.interrupted = true;
    res.signal = guard->stopped_by_signal();
    res.checkpoint = guard->last_checkpoint();
    return res;
  };

  const bool restarted_in_rotation = ck && progress.phase == "rotation";
  if (progress.phase == "fill") {
    if (guard) sim.add_observer(guard);
    leg_start = std::chrono::steady_clock::now();
    const bool settled = settle(sim, c, progress.quiet_checks, stop);
    if (!settled) return interrupted();  // its checkpoint counted this leg's seconds
    progress.fill_seconds += seconds_since(leg_start);
    progress.fill_steps = sim.step_count();
    progress.settled_height = 2 * grain_totals(sim).mean_z;
    progress.phase = "rotation";
    progress.rotation_start_step = sim.step_count();
    progress.rotation_start_time = sim.time();
    sim.clear_controls_and_observers();  // the guard comes back after the rotation's observers
    if (talk)
      std::printf("filled: N = %lld grains + %lld wall particles, target H = %.4g m, settled H = 2<z> = %.4g m "
                  "(%ld steps, %.1f s)\n", static_cast<long long>(res.grains), static_cast<long long>(res.wall_particles),
                  res.target_height, progress.settled_height, progress.fill_steps, progress.fill_seconds);
  }
  res.fill_steps = progress.fill_steps;
  res.fill_seconds = progress.fill_seconds;
  res.settled_height = progress.settled_height;

  start_rotation(setup, c.omega);
  const double t_start = progress.rotation_start_time;
  const long steps = std::lround(c.rotation_time / c.common.dt);
  const long remaining = std::max(0L, steps - (sim.step_count() - progress.rotation_start_step));
  const long measure_from = std::lround(c.measure_start / c.common.dt);
  const long sample_every = std::max<long>(1, std::lround(c.sample_interval / c.common.dt));
  auto torque = std::make_shared<WallTorqueMeter>(setup.walls, sim);
  if (restarted_in_rotation) torque->load(ck->extras);
  series->set_torque_meter(torque);
  series->t0 = t_start;
  sim.add_observer(torque);
  sim.add_observer(series);
  leg_start = std::chrono::steady_clock::now();
  sim.add_observer(std::make_shared<ProgressObserver>("rotation", remaining, !talk));
  sim.add_observer(std::make_shared<FieldSampler>(fields, sample_every, t_start + (measure_from - 0.5) * c.common.dt));
  // Last: a checkpoint taken at a step holds what every other observer did at that step.
  if (guard) sim.add_observer(guard);
  const long step_before = sim.step_count();
  sim.run(remaining, stop);
  if (guard) {
    guard->checkpoint_at_end(sim);
    res.checkpoint = guard->last_checkpoint();
    if (guard->stop_requested()) return interrupted();
  }
  res.final_count = sim.global_count();
  res.rotation_steps = steps;
  const double leg_seconds = seconds_since(leg_start);
  res.rotation_seconds = progress.rotation_seconds + leg_seconds;  // all legs of a resumed run
  const double n_all = static_cast<double>(res.grains + res.wall_particles);
  const double steps_here = static_cast<double>(sim.step_count() - step_before);
  res.particle_steps_per_second = leg_seconds > 0 ? n_all * steps_here / leg_seconds : 0;  // this leg's

  // Measurements.
  const RZFields f = fields->fields(sim);
  res.bands = fit_bands(f, c.omega);
  auto band_at = [&](double z) {
    BandFit best;
    double dist = 1e300;
    for (const BandFit& b : res.bands)
      if (b.ok && std::abs(b.z - z) < dist) { dist = std::abs(b.z - z); best = b; }
    return best;
  };
  res.surface = band_at(res.settled_height - 1.5 * in.mean_diameter);
  res.mid_height = band_at(0.5 * res.settled_height);
  res.local = band_centre_rheology(f, c.band_rate_fraction);
  write_split_bottom_output(file, c, res, f);
  return res;
}

}  // namespace rheodem
