#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "cases/split_bottom/split_bottom.hpp"
#include "cases/split_bottom/split_bottom_fields.hpp"

namespace rheodem {

std::vector<LocalRheology> band_centre_rheology(const RZFields& f, double rate_fraction) {
  std::vector<LocalRheology> out;
  const RZGrid& g = f.grid;
  for (int k = 0; k < g.nz; ++k) {
    LocalRheology L;
    L.z = g.z_centre(k);
    double max_rate = 0;
    for (int i = 0; i < g.nr; ++i) {
      const int c = g.index(i, k);
      if (f.count[c] >= 0.5 && std::isfinite(f.strain_rate[c])) max_rate = std::max(max_rate, f.strain_rate[c]);
    }
    for (int i = 0; i < g.nr && max_rate > 0; ++i) {
      const int c = g.index(i, k);
      if (f.count[c] < 0.5 || !(f.strain_rate[c] > rate_fraction * max_rate) || !(f.pressure[c] > 0) ||
          !std::isfinite(f.inertial_number[c] + f.mu[c] + f.volume_fraction[c] + f.coordination[c]))
        continue;
      L.strain_rate += f.strain_rate[c];
      L.I += f.inertial_number[c];
      L.p_star += f.p_star[c];
      L.phi += f.volume_fraction[c];
      L.mu += f.mu[c];
      L.C += f.coordination[c];
      ++L.cells;
    }
    if (L.cells > 0) {
      const double n = L.cells;
      L.strain_rate /= n; L.I /= n; L.p_star /= n; L.phi /= n; L.mu /= n; L.C /= n;
    }
    out.push_back(L);
  }
  return out;
}

WallTorques local_wall_torques(const Simulation& sim, const SmoothWalls& walls) {
  const Particles& p = sim.particles();
  WallTorques t;
  for (std::size_t i = 0; i < p.n_owned; ++i) {
    const Motion kind = motion_of(p, i);
    if (kind == Motion::free) continue;
    // Gravity on a wall particle is along z: no torque about z, so this is the grains' torque.
    const double about_axis = cross(p.x[i], p.ft[i].f).z + p.ft[i].t.z;
    (kind == Motion::fixed ? t.fixed : t.rotating) += about_axis;
  }
  t.fixed += walls.cylinder_torque(0) + walls.floor_torque(0, false);
  t.rotating += walls.cylinder_torque(1) + walls.floor_torque(0, true);
  return t;
}

namespace {

WallTorques global_wall_torques(const Simulation& sim, const SmoothWalls& walls) {
  const WallTorques local = local_wall_torques(sim, walls);
  double b[2] = {local.fixed, local.rotating};
  sim.domain().sum_in_place(b, 2);
  return {b[0], b[1]};
}

}  // namespace

WallTorqueMeter::WallTorqueMeter(std::shared_ptr<const SmoothWalls> walls, const Simulation& sim)
    : walls_(std::move(walls)), last_(global_wall_torques(sim, *walls_)), last_step_(sim.step_count()),
      since_(sim.time()) {
  interval = 1;
}

void WallTorqueMeter::observe(const Simulation& sim) {
  if (sim.step_count() == last_step_) return;  // already taken by take_mean at this step
  if (sim.step_count() != last_step_ + 1)
    throw std::logic_error("WallTorqueMeter must observe every step (last at " + std::to_string(last_step_) +
                           ", now " + std::to_string(sim.step_count()) + ")");
  const WallTorques now = global_wall_torques(sim, *walls_);
  const double h = 0.5 * sim.dt();
  integral_.fixed += h * (last_.fixed + now.fixed);
  integral_.rotating += h * (last_.rotating + now.rotating);
  last_ = now;
  last_step_ = sim.step_count();
}

WallTorques WallTorqueMeter::take_mean(const Simulation& sim) {
  observe(sim);  // this step, if the meter has not seen it yet (observer order does not matter)
  const double elapsed = sim.time() - since_;
  const WallTorques mean = elapsed > 0 ? WallTorques{integral_.fixed / elapsed, integral_.rotating / elapsed} : last_;
  integral_ = {};
  since_ = sim.time();
  return mean;
}

void WallTorqueMeter::save(CheckpointExtras& x) const {
  x.arrays["wall_torque.state"] = {last_.fixed, last_.rotating, integral_.fixed, integral_.rotating,
                                   static_cast<double>(last_step_), since_};
}

void WallTorqueMeter::load(const CheckpointExtras& x) {
  const std::vector<double>& s = x.array("wall_torque.state");
  if (s.size() != 6) throw CheckpointError("checkpoint: 'wall_torque.state' has " + std::to_string(s.size()) + " values, expected 6");
  last_ = {s[0], s[1]};
  integral_ = {s[2], s[3]};
  last_step_ = static_cast<long>(s[4]);
  since_ = s[5];
}

void write_split_bottom_output(const std::shared_ptr<RunFile>& file, const SplitBottomConfig& c,
                               const SplitBottomResult& r, const RZFields& f) {
  if (!file) return;
  const RZGrid& g = f.grid;
  std::vector<double> rc, zc;
  for (int i = 0; i < g.nr; ++i) rc.push_back(g.r_centre(i));
  for (int k = 0; k < g.nz; ++k) zc.push_back(g.z_centre(k));
  file->write_array("/split_bottom/grid/r", rc);
  file->write_array("/split_bottom/grid/z", zc);
  // Fields: row major, index k * nr + i (z rows).
  file->write_array("/split_bottom/fields/count", f.count);
  std::vector<double> w(f.omega.size()), we(f.omega.size());
  for (std::size_t q = 0; q < w.size(); ++q) {
    w[q] = c.omega > 0 ? f.omega[q] / c.omega : 0;
    we[q] = c.omega > 0 ? f.omega_err[q] / c.omega : 0;
  }
  file->write_array("/split_bottom/fields/omega_over_Omega", w);
  file->write_array("/split_bottom/fields/omega_over_Omega_err", we);
  file->write_array("/split_bottom/fields/volume_fraction", f.volume_fraction);
  file->write_array("/split_bottom/fields/pressure", f.pressure);
  file->write_array("/split_bottom/fields/shear_stress", f.shear_stress);
  file->write_array("/split_bottom/fields/coordination", f.coordination);
  file->write_array("/split_bottom/fields/strain_rate", f.strain_rate);
  file->write_array("/split_bottom/fields/inertial_number", f.inertial_number);
  file->write_array("/split_bottom/fields/p_star", f.p_star);
  file->write_array("/split_bottom/fields/mu", f.mu);
  std::vector<double> z, cen, cen_e, wid, wid_e, ok;
  for (const BandFit& b : r.bands) {
    z.push_back(b.z); cen.push_back(b.centre); cen_e.push_back(b.centre_err);
    wid.push_back(b.width); wid_e.push_back(b.width_err); ok.push_back(b.ok ? 1 : 0);
  }
  file->write_array("/split_bottom/band/z", z);
  file->write_array("/split_bottom/band/centre", cen);
  file->write_array("/split_bottom/band/centre_err", cen_e);
  file->write_array("/split_bottom/band/width", wid);
  file->write_array("/split_bottom/band/width_err", wid_e);
  file->write_array("/split_bottom/band/fit_ok", ok);
  std::vector<double> I, ps, phi, mu, C, cells;
  for (const LocalRheology& L : r.local) {
    I.push_back(L.I); ps.push_back(L.p_star); phi.push_back(L.phi); mu.push_back(L.mu); C.push_back(L.C);
    cells.push_back(L.cells);
  }
  file->write_array("/split_bottom/band_centre/I", I);
  file->write_array("/split_bottom/band_centre/p_star", ps);
  file->write_array("/split_bottom/band_centre/phi", phi);
  file->write_array("/split_bottom/band_centre/mu", mu);
  file->write_array("/split_bottom/band_centre/C", C);
  file->write_array("/split_bottom/band_centre/cells", cells);
  file->write_attributes("/split_bottom",
      {{"grains", static_cast<double>(r.grains)}, {"wall_particles", static_cast<double>(r.wall_particles)},
       {"final_count", static_cast<double>(r.final_count)}, {"inner_radius", c.inner_radius},
       {"split_radius", c.split_radius}, {"outer_radius", c.outer_radius},
       {"target_height", r.target_height}, {"settled_height", r.settled_height},
       {"surface_z", r.surface.z}, {"surface_centre", r.surface.centre}, {"surface_centre_err", r.surface.centre_err},
       {"surface_width", r.surface.width}, {"surface_width_err", r.surface.width_err},
       {"mid_z", r.mid_height.z}, {"mid_centre", r.mid_height.centre}, {"mid_centre_err", r.mid_height.centre_err},
       {"mid_width", r.mid_height.width}, {"mid_width_err", r.mid_height.width_err},
       {"fill_steps", static_cast<double>(r.fill_steps)}, {"rotation_steps", static_cast<double>(r.rotation_steps)},
       {"fill_seconds", r.fill_seconds}, {"rotation_seconds", r.rotation_seconds},
       {"particle_steps_per_second", r.particle_steps_per_second}, {"samples", static_cast<double>(f.samples)}, {"cg_width", c.cg_width}},
      {{"fields", "coarse-grained (analysis/cg/cg.hpp, coordinates rz, Gaussian kernel of width cg_width) at the "
                  "grid's nodes; stress = kinetic + contact; row major k * nr + i"}});
  file->flush();
}

}  // namespace rheodem
