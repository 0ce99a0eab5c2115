// TEMPORARY binning implementation of RZFieldSource: to be replaced by the coarse-graining
// module's cylindrical (r, z) fields at merge (see split_bottom_fields.hpp).
#include "cases/split_bottom/split_bottom_fields.hpp"

#include <cmath>
#include <numbers>

#include "boundaries/walls.hpp"

namespace rheodem {

BinnedRZFields::BinnedRZFields(RZGrid grid, double opening) : grid_(grid), opening_(opening) {
  for (auto* v : {&n_, &omega_, &omega1_sample_, &omega2_sample_, &occupied_, &solid_, &pressure_, &shear_, &contacts_}) v->assign(grid_.size(), 0.0);
}

namespace {

// Deviatoric invariant sqrt(J2) and pressure of a stress tensor.
void invariants(const Mat3& s, double& pressure, double& shear) {
  pressure = s.trace() / 3.0;
  double j2 = 0;
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) {
      const double dev = s.m[a][b] - (a == b ? pressure : 0.0);
      j2 += 0.5 * dev * dev;
    }
  shear = std::sqrt(j2);
}

}  // namespace

void BinnedRZFields::sample(const Simulation& sim) {
  const Particles& p = sim.particles();
  const std::size_t nc = grid_.size();
  // per cell, this sample: count, sum omega, solid volume, virial (9), contacts
  std::vector<double> buf(nc * 13, 0.0);
  auto cell_of = [&](const Vec3& x) -> long {
    const double r = std::hypot(x.x, x.y);
    const int i = static_cast<int>(std::floor((r - grid_.r0) / grid_.dr()));
    const int k = static_cast<int>(std::floor((x.z - grid_.z0) / grid_.dz()));
    if (i < 0 || i >= grid_.nr || k < 0 || k >= grid_.nz) return -1;
    return grid_.index(i, k);
  };
  const ContactSums& sums = sim.contact_sums();
  const bool have_sums = sums.virial.size() == p.n_owned;
  for (std::size_t a = 0; a < p.n_owned; ++a) {
    if (motion_of(p, a) != Motion::free) continue;
    const long c = cell_of(p.x[a]);
    if (c < 0) continue;
    double* b = buf.data() + c * 13;
    const Vec3& x = p.x[a];
    const double r2 = x.x * x.x + x.y * x.y;
    b[0] += 1;
    b[1] += (x.x * p.v[a].y - x.y * p.v[a].x) / r2;  // v_phi / r
    b[2] += 4.0 / 3.0 * std::numbers::pi * p.radius[a] * p.radius[a] * p.radius[a];
    if (have_sums) {
      // In the local (r, phi, z) basis: the Cartesian components of the stress turn with phi,
      // and summing them over the angle would cancel part of the shear stress (more so the
      // wider the wedge). Q V Q^T with the rows of Q the local unit vectors.
      const double rr = std::sqrt(r2), cs = x.x / rr, sn = x.y / rr;
      const double Q[3][3] = {{cs, sn, 0}, {-sn, cs, 0}, {0, 0, 1}};
      const Mat3& V = sums.virial[a];
      for (int u = 0; u < 3; ++u)
        for (int w = 0; w < 3; ++w) {
          double q = 0;
          for (int k = 0; k < 3; ++k)
            for (int l = 0; l < 3; ++l) q += Q[u][k] * V.m[k][l] * Q[w][l];
          b[3 + 3 * u + w] += q;
        }
      b[12] += sums.contacts[a];
    }
  }
  sim.domain().sum_in_place(buf.data(), static_cast<int>(buf.size()));
  for (std::size_t c = 0; c < nc; ++c) {
    const double* b = buf.data() + c * 13;
    const int i = static_cast<int>(c % grid_.nr);
    const double ra = grid_.r0 + i * grid_.dr(), rb = ra + grid_.dr();
    const double volume = 0.5 * opening_ * (rb * rb - ra * ra) * grid_.dz();
    Mat3 s;
    for (int u = 0; u < 3; ++u)
      for (int w = 0; w < 3; ++w) s.m[u][w] = b[3 + 3 * u + w] / volume;
    double pr, sh;
    invariants(s, pr, sh);
    n_[c] += b[0];
    omega_[c] += b[1];
    if (b[0] > 0) {
      omega1_sample_[c] += b[1] / b[0];
      omega2_sample_[c] += (b[1] / b[0]) * (b[1] / b[0]);
      occupied_[c] += 1;
    }
    solid_[c] += b[2] / volume;
    pressure_[c] += pr;
    shear_[c] += sh;
    contacts_[c] += 2.0 * b[12];  // each pair counted once at its owner: two contact ends
  }
  ++samples_;
}

RZFields BinnedRZFields::fields(const Simulation&) const {
  RZFields f;
  f.grid = grid_;
  f.samples = samples_;
  const std::size_t nc = grid_.size();
  for (auto* v : {&f.count, &f.omega, &f.omega_err, &f.volume_fraction, &f.pressure, &f.shear_stress,
                  &f.coordination, &f.strain_rate})
    v->assign(nc, 0.0);
  if (samples_ == 0) return f;
  const double S = static_cast<double>(samples_);
  for (std::size_t c = 0; c < nc; ++c) {
    f.count[c] = n_[c] / S;
    f.volume_fraction[c] = solid_[c] / S;
    f.pressure[c] = pressure_[c] / S;
    f.shear_stress[c] = shear_[c] / S;
    if (n_[c] == 0) continue;
    f.omega[c] = omega_[c] / n_[c];
    f.coordination[c] = contacts_[c] / n_[c];
    // Standard error from the spread of the per-sample means (samples taken as independent).
    const double m = occupied_[c], mean = omega1_sample_[c] / m;
    const double var = std::max(0.0, omega2_sample_[c] / m - mean * mean);
    f.omega_err[c] = m > 1 ? std::sqrt(var / (m - 1)) : 0.0;
  }
  // Strain rate of the azimuthal flow v_phi = omega(r, z) r: gamma_dot = r |grad omega|.
  for (int k = 0; k < grid_.nz; ++k)
    for (int i = 0; i < grid_.nr; ++i) {
      auto at = [&](int ii, int kk) { return f.omega[grid_.index(ii, kk)]; };
      const int i0 = std::max(0, i - 1), i1 = std::min(grid_.nr - 1, i + 1);
      const int k0 = std::max(0, k - 1), k1 = std::min(grid_.nz - 1, k + 1);
      const double dwdr = (at(i1, k) - at(i0, k)) / ((i1 - i0) * grid_.dr());
      const double dwdz = (at(i, k1) - at(i, k0)) / ((k1 - k0) * grid_.dz());
      f.strain_rate[grid_.index(i, k)] = grid_.r_centre(i) * std::hypot(dwdr, dwdz);
    }
  return f;
}

}  // namespace rheodem
