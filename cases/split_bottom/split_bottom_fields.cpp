// The split-bottom (r, z) fields from the coarse-graining module (see split_bottom_fields.hpp).
#include "cases/split_bottom/split_bottom_fields.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace rheodem {

namespace {

cg::Definition rz_definition(const RZGrid& g, double opening, double width, double d, double rho, double k) {
  cg::Definition def;
  def.name = "split_bottom";
  def.coordinates = cg::Coordinates::rz;
  def.kernel = cg::KernelShape::gaussian;
  def.width = width;
  def.nodes = {g.nr, 1, g.nz};
  def.lo = {g.r0, 0, g.z0};
  def.hi = {g.r1, 0, g.z1};
  def.axis_x = def.axis_y = 0;  // the wedge's axis
  def.angle = opening;
  def.mean_diameter = d;
  def.particle_density = rho;
  def.stiffness = k;
  return def;
}

const std::vector<double>& field_of(const cg::Fields& f, const std::string& name, bool error = false) {
  for (std::size_t q = 0; q < f.names.size(); ++q)
    if (f.names[q] == name) return error ? f.error[q] : f.mean[q];
  throw std::logic_error("CG field '" + name + "' missing");
}

}  // namespace

CGRZFields::CGRZFields(RZGrid grid, double opening, double width, double mean_diameter, double particle_density,
                       double stiffness)
    : grid_(grid), opening_(opening),
      cg_(rz_definition(grid, opening, width, mean_diameter, particle_density, stiffness)) {}

void CGRZFields::sample(const Simulation& sim) { cg_.accumulate(cg_.evaluate(sim)); }

RZFields CGRZFields::fields(const Simulation& sim) const {
  RZFields out;
  out.grid = grid_;
  out.samples = cg_.state().samples;
  const std::size_t n = grid_.size();
  for (auto* v : {&out.count, &out.omega, &out.omega_err, &out.volume_fraction, &out.pressure, &out.shear_stress,
                  &out.coordination, &out.strain_rate, &out.inertial_number, &out.p_star, &out.mu})
    v->assign(n, 0.0);
  if (out.samples == 0) return out;
  const cg::Fields f = cg_.result(sim.cell());
  const auto& number = field_of(f, "number_density");
  const auto& velocity = field_of(f, "velocity");
  const auto& velocity_err = field_of(f, "velocity", true);
  for (int k = 0; k < grid_.nz; ++k)
    for (int i = 0; i < grid_.nr; ++i) {
      const std::size_t c = grid_.index(i, k);
      const double r = grid_.r_centre(i);
      out.count[c] = number[c] * opening_ * r * grid_.dr() * grid_.dz();
      // Nodes the grains never reached have no velocity (0 / 0): they count as empty.
      const bool filled = number[c] > 0 && std::isfinite(velocity[3 * c + 1]);
      out.omega[c] = filled ? velocity[3 * c + 1] / r : 0;  // (r, phi, z) basis: [1] is v_phi
      out.omega_err[c] = filled && std::isfinite(velocity_err[3 * c + 1]) ? velocity_err[3 * c + 1] / r : 0;
      if (!filled) out.count[c] = 0;
    }
  out.volume_fraction = field_of(f, "volume_fraction");
  out.pressure = field_of(f, "pressure");
  out.shear_stress = field_of(f, "shear_stress");
  out.coordination = field_of(f, "coordination");
  out.strain_rate = field_of(f, "shear_rate");
  out.inertial_number = field_of(f, "inertial_number");
  out.p_star = field_of(f, "p_star");
  out.mu = field_of(f, "mu");
  return out;
}

}  // namespace rheodem
