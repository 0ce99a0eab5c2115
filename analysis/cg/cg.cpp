#include "analysis/cg/cg.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "analysis/output/run_file.hpp"
#include "core/config.hpp"

namespace rheodem::cg {

namespace {

constexpr double kPi = std::numbers::pi;

// Components of u in the local cylindrical basis (r, phi, z) at angle phi.
Vec3 to_cylindrical(const Vec3& u, double cos_p, double sin_p) {
  return {cos_p * u.x + sin_p * u.y, -sin_p * u.x + cos_p * u.y, u.z};
}

long floor_div_mod(long i, long n) { return ((i % n) + n) % n; }

}  // namespace

const char* name_of(KernelShape k) { return k == KernelShape::gaussian ? "gaussian" : "lucy"; }

const char* name_of(Coordinates c) {
  switch (c) {
    case Coordinates::zero_d: return "0d";
    case Coordinates::x: return "x";
    case Coordinates::y: return "y";
    case Coordinates::z: return "z";
    case Coordinates::xy: return "xy";
    case Coordinates::xz: return "xz";
    case Coordinates::yz: return "yz";
    case Coordinates::xyz: return "xyz";
    case Coordinates::rz: return "rz";
  }
  return "?";
}

// --- kernel ---------------------------------------------------------------------------------

void gauss_legendre(int n, std::vector<double>& x, std::vector<double>& w) {
  x.assign(n, 0);
  w.assign(n, 0);
  for (int k = 0; k < n; ++k) {
    double t = std::cos(kPi * (k + 0.75) / (n + 0.5));  // Newton on P_n from the usual guess
    for (int it = 0; it < 100; ++it) {
      double p0 = 1, p1 = t;
      for (int m = 2; m <= n; ++m) {
        const double p2 = ((2 * m - 1) * t * p1 - (m - 1) * p0) / m;
        p0 = p1;
        p1 = p2;
      }
      const double pn = n == 1 ? t : p1, pn1 = n == 1 ? 1 : p0;
      const double dp = n * (t * pn - pn1) / (t * t - 1);
      const double dt = pn / dp;
      t -= dt;
      if (std::abs(dt) < 1e-16) {
        x[k] = 0.5 * (1 - t);
        w[k] = 1.0 / ((1 - t * t) * dp * dp);  // 2 / ((1 - t^2) P_n'^2), halved for [0, 1]
        break;
      }
    }
  }
}

Kernel::Kernel(KernelShape shape, double width, int dims, int quadrature_points)
    : shape_(shape), width_(width) {
  if (!(width > 0)) throw std::invalid_argument("cg kernel width must be positive");
  const double w = width;
  if (shape == KernelShape::gaussian) {
    cutoff_ = 3 * w;
    const double e = std::exp(-4.5), erf3 = std::erf(3 / std::sqrt(2.0));
    const double integral = dims == 1   ? std::sqrt(2 * kPi) * w * erf3
                            : dims == 2 ? 2 * kPi * w * w * (1 - e)
                                        : std::pow(2 * kPi, 1.5) * w * w * w * (erf3 - std::sqrt(2 / kPi) * 3 * e);
    norm_ = 1 / integral;
  } else {
    cutoff_ = w;
    const double c = w;
    norm_ = dims == 1 ? 5 / (4 * c) : dims == 2 ? 5 / (kPi * c * c) : 105 / (16 * kPi * c * c * c);
  }
  gauss_legendre(quadrature_points, gl_x_, gl_w_);
}

double Kernel::value(double r2) const {
  if (r2 >= cutoff_ * cutoff_) return 0;
  if (shape_ == KernelShape::gaussian) return norm_ * std::exp(-r2 / (2 * width_ * width_));
  const double q = std::sqrt(r2) / cutoff_, u = 1 - q;
  return norm_ * (1 + 3 * q) * u * u * u;
}

double Kernel::line_integral(double A, double B, double C) const {
  const double c2 = cutoff_ * cutoff_;
  if (A <= 1e-28 * c2) return value(C);  // no extent in the resolved coordinates
  // The part of [0, 1] inside the cut-off ball: A s^2 + 2 B s + C < c^2.
  const double disc = B * B - A * (C - c2);
  if (disc <= 0) return 0;
  const double sq = std::sqrt(disc);
  const double s0 = std::max(0.0, (-B - sq) / A), s1 = std::min(1.0, (-B + sq) / A);
  if (s1 <= s0) return 0;
  const double len = s1 - s0, root_a = std::sqrt(A);
  if (shape_ == KernelShape::gaussian && root_a * len > 1e-4 * width_) {
    // Exact: A s^2 + 2Bs + C = A (s + B/A)^2 + C', and the Gaussian integrates to erf.
    const double shift = B / A, c_perp = std::max(0.0, C - B * shift);
    const double k = root_a / (std::sqrt(2.0) * width_);
    return norm_ * std::exp(-c_perp / (2 * width_ * width_)) * std::sqrt(kPi) / (2 * k) *
           (std::erf(k * (s1 + shift)) - std::erf(k * (s0 + shift)));
  }
  // Gauss-Legendre, split at the point closest to the node: there the distance has a kink (or
  // nearly so), which would otherwise cost the rule its order.
  auto rule = [&](double a, double b) {
    double sum = 0;
    for (std::size_t q = 0; q < gl_x_.size(); ++q) {
      const double s = a + (b - a) * gl_x_[q];
      sum += gl_w_[q] * value(std::max(0.0, (A * s + 2 * B) * s + C));
    }
    return (b - a) * sum;
  };
  const double closest = -B / A;
  if (closest > s0 && closest < s1) return rule(s0, closest) + rule(closest, s1);
  return rule(s0, s1);
}

// --- fields ---------------------------------------------------------------------------------

const std::vector<FieldSpec>& snapshot_fields() {
  static const std::vector<FieldSpec> f = {
      {"number_density", 1, "L^-3"},      {"density", 1, "M L^-3"},
      {"volume_fraction", 1, "1"},        {"momentum", 3, "M L^-2 T^-1"},
      {"velocity", 3, "L T^-1"},          {"kinetic_stress", 9, "M L^-1 T^-2"},
      {"contact_stress", 9, "M L^-1 T^-2"}, {"stress", 9, "M L^-1 T^-2"},
      {"coordination", 1, "1"},           {"fabric", 9, "1"}};
  return f;
}

const std::vector<FieldSpec>& derived_fields() {
  static const std::vector<FieldSpec> f = {
      {"strain_rate", 9, "T^-1"}, {"pressure", 1, "M L^-1 T^-2"}, {"shear_stress", 1, "M L^-1 T^-2"},
      {"mu", 1, "1"},             {"shear_rate", 1, "T^-1"},      {"inertial_number", 1, "1"},
      {"p_star", 1, "1"}};
  return f;
}

namespace {
constexpr int kValues = 46;  // components of all snapshot fields
}

// --- grid -----------------------------------------------------------------------------------

CoarseGraining::CoarseGraining(Definition def)
    : def_(std::move(def)),
      kernel_(def_.kernel, def_.coordinates == Coordinates::zero_d ? 1.0 : def_.width,
              def_.coordinates == Coordinates::rz ? 2
              : def_.coordinates == Coordinates::xyz ? 3
              : (def_.coordinates == Coordinates::xy || def_.coordinates == Coordinates::xz ||
                 def_.coordinates == Coordinates::yz)
                  ? 2
                  : 1,
              def_.quadrature_points) {
  std::vector<int> carts;
  switch (def_.coordinates) {
    case Coordinates::zero_d: break;
    case Coordinates::x: carts = {0}; break;
    case Coordinates::y: carts = {1}; break;
    case Coordinates::z: carts = {2}; break;
    case Coordinates::xy: carts = {0, 1}; break;
    case Coordinates::xz: carts = {0, 2}; break;
    case Coordinates::yz: carts = {1, 2}; break;
    case Coordinates::xyz: carts = {0, 1, 2}; break;
    case Coordinates::rz: carts = {-1, 2}; break;
  }
  dims_ = static_cast<int>(carts.size());
  for (int a = 0; a < dims_; ++a) {
    Axis& ax = axes_[a];
    ax.cart = carts[a];
    const int slot = ax.cart < 0 ? 0 : ax.cart;
    ax.n = def_.nodes[slot];
    ax.lo = def_.lo[slot];
    ax.hi = def_.hi[slot];
    ax.periodic_box = ax.cart >= 0 && !(ax.hi > ax.lo) && def_.coordinates != Coordinates::rz;
    if (ax.n < 1) throw std::invalid_argument("cg '" + def_.name + "': node count must be at least 1");
    if (!ax.periodic_box && !(ax.hi > ax.lo))
      throw std::invalid_argument("cg '" + def_.name + "': empty node range along axis " + std::to_string(a));
  }
  nodes_ = 1;
  for (int a = 0; a < dims_; ++a) {
    stride_[a] = nodes_;
    nodes_ *= axes_[a].n;
  }
}

double CoarseGraining::axis_lo(int a, const Vec3&) const { return axes_[a].periodic_box ? 0.0 : axes_[a].lo; }
double CoarseGraining::axis_h(int a, const Vec3& box) const {
  const Axis& ax = axes_[a];
  return (ax.periodic_box ? box[ax.cart] : ax.hi - ax.lo) / ax.n;
}

double CoarseGraining::cell_volume(const Vec3& box) const {
  if (def_.coordinates == Coordinates::rz) return 0;  // depends on r: angle * r dr dz
  double v = box.x * box.y * box.z;
  for (int a = 0; a < dims_; ++a) v *= axis_h(a, box) / box[axes_[a].cart];
  return v;
}

namespace {

// Node indices (and signed offset node - point along that axis) within reach on one axis.
struct AxisHits {
  std::vector<std::pair<std::size_t, double>> hits;
};

}  // namespace

// Calls f(node, psi, image) for every node the kernel at point x reaches (with images).
template <class F>
void CoarseGraining::deposit_point(const Simulation& sim, const Vec3& x, F&& f) const {
  const PeriodicCell& cell = sim.cell();
  const Vec3 box = cell.length();
  if (def_.coordinates == Coordinates::zero_d) {
    f(std::size_t{0}, 1.0 / cell.volume(), Image{});
    return;
  }
  const double c = kernel_.cutoff();
  if (def_.coordinates == Coordinates::rz) {
    const double r = std::hypot(x.x - def_.axis_x, x.y - def_.axis_y), z = x.z;
    const double hr = axis_h(0, box), hz = axis_h(1, box), lr = axes_[0].lo, lz = axes_[1].lo;
    const long r0 = std::max(0L, static_cast<long>(std::ceil((r - c - lr) / hr - 0.5)));
    const long r1 = std::min(axes_[0].n - 1L, static_cast<long>(std::floor((r + c - lr) / hr - 0.5)));
    const long z0 = std::max(0L, static_cast<long>(std::ceil((z - c - lz) / hz - 0.5)));
    const long z1 = std::min(axes_[1].n - 1L, static_cast<long>(std::floor((z + c - lz) / hz - 0.5)));
    for (long iz = z0; iz <= z1; ++iz) {
      const double dz = lz + (iz + 0.5) * hz - z;
      for (long ir = r0; ir <= r1; ++ir) {
        const double rn = lr + (ir + 0.5) * hr, dr = rn - r;
        const double psi = kernel_.value(dr * dr + dz * dz);
        if (psi > 0) f(static_cast<std::size_t>(ir * stride_[0] + iz * stride_[1]), psi / (def_.angle * rn), Image{});
      }
    }
    return;
  }
  double inv_cross = 1;
  bool resolved[3] = {false, false, false};
  for (int a = 0; a < dims_; ++a) resolved[axes_[a].cart] = true;
  for (int d = 0; d < 3; ++d)
    if (!resolved[d]) inv_cross /= box[d];
  // Images across y are built by the cell (Lees-Edwards shift and velocity jump); x and z wrap.
  const bool y_images = resolved[1] && cell.periodic(1);
  thread_local std::array<AxisHits, 3> hits;
  for (int iy = y_images ? -1 : 0; iy <= (y_images ? 1 : 0); ++iy) {
    const double yi = x.y + iy * box.y;
    if (iy != 0 && (yi < -c || yi >= box.y + c)) continue;
    const Image im{0, static_cast<std::int8_t>(iy), 0, 0};
    const Vec3 xi = cell.image_position(x, im);
    bool any = true;
    for (int a = 0; a < dims_; ++a) {
      const Axis& ax = axes_[a];
      const double lo = axis_lo(a, box), h = axis_h(a, box), p = xi[ax.cart];
      long i0 = static_cast<long>(std::ceil((p - c - lo) / h - 0.5));
      long i1 = static_cast<long>(std::floor((p + c - lo) / h - 0.5));
      const bool wrap = ax.periodic_box && ax.cart != 1;
      if (!wrap) {
        i0 = std::max(i0, 0L);
        i1 = std::min(i1, ax.n - 1L);
      }
      hits[a].hits.clear();
      for (long i = i0; i <= i1; ++i) {
        const double d = lo + (i + 0.5) * h - p;
        if (d * d < c * c) hits[a].hits.emplace_back(static_cast<std::size_t>(wrap ? floor_div_mod(i, ax.n) : i), d);
      }
      if (hits[a].hits.empty()) any = false;
    }
    if (!any) continue;
    static const std::vector<std::pair<std::size_t, double>> none{{0, 0.0}};
    const auto& h0 = hits[0].hits;
    const auto& h1 = dims_ > 1 ? hits[1].hits : none;
    const auto& h2 = dims_ > 2 ? hits[2].hits : none;
    for (const auto& [k2, d2] : h2)
      for (const auto& [k1, d1] : h1)
        for (const auto& [k0, d0] : h0) {
          const double psi = kernel_.value(d0 * d0 + d1 * d1 + d2 * d2);
          if (psi > 0) f(k0 * stride_[0] + k1 * stride_[1] + k2 * stride_[2], psi * inv_cross, im);
        }
  }
}

// Calls f(node, weight) with weight the line integral of psi along the branch from xi to
// xi - rij, for every node it reaches (with images).
template <class F>
void CoarseGraining::deposit_segment(const Simulation& sim, const Vec3& xi, const Vec3& rij, F&& f) const {
  const PeriodicCell& cell = sim.cell();
  const Vec3 box = cell.length();
  if (def_.coordinates == Coordinates::zero_d) {
    f(std::size_t{0}, 1.0 / cell.volume());
    return;
  }
  if (def_.coordinates == Coordinates::rz) {
    // The (r, z) path is curved: Gauss-Legendre over the whole branch.
    thread_local std::vector<double> gx, gw;
    if (static_cast<int>(gx.size()) != def_.quadrature_points) gauss_legendre(def_.quadrature_points, gx, gw);
    for (std::size_t q = 0; q < gx.size(); ++q)
      deposit_point(sim, xi - gx[q] * rij, [&](std::size_t node, double psi, Image) { f(node, gw[q] * psi); });
    return;
  }
  const double c = kernel_.cutoff();
  double inv_cross = 1;
  bool resolved[3] = {false, false, false};
  for (int a = 0; a < dims_; ++a) resolved[axes_[a].cart] = true;
  for (int d = 0; d < 3; ++d)
    if (!resolved[d]) inv_cross /= box[d];
  double A = 0;
  for (int a = 0; a < dims_; ++a) A += rij[axes_[a].cart] * rij[axes_[a].cart];
  const bool y_images = resolved[1] && cell.periodic(1);
  const double y_lo = std::min(xi.y, xi.y - rij.y), y_hi = std::max(xi.y, xi.y - rij.y);
  thread_local std::array<AxisHits, 3> hits;
  for (int iy = y_images ? -1 : 0; iy <= (y_images ? 1 : 0); ++iy) {
    if (iy != 0 && (y_hi + iy * box.y < -c || y_lo + iy * box.y >= box.y + c)) continue;
    const Image im{0, static_cast<std::int8_t>(iy), 0, 0};
    const Vec3 x0 = cell.image_position(xi, im);
    bool any = true;
    for (int a = 0; a < dims_; ++a) {
      const Axis& ax = axes_[a];
      const double lo = axis_lo(a, box), h = axis_h(a, box), p = x0[ax.cart], q = p - rij[ax.cart];
      long i0 = static_cast<long>(std::ceil((std::min(p, q) - c - lo) / h - 0.5));
      long i1 = static_cast<long>(std::floor((std::max(p, q) + c - lo) / h - 0.5));
      const bool wrap = ax.periodic_box && ax.cart != 1;
      if (!wrap) {
        i0 = std::max(i0, 0L);
        i1 = std::min(i1, ax.n - 1L);
      }
      hits[a].hits.clear();
      for (long i = i0; i <= i1; ++i)
        hits[a].hits.emplace_back(static_cast<std::size_t>(wrap ? floor_div_mod(i, ax.n) : i), lo + (i + 0.5) * h - p);
      if (hits[a].hits.empty()) any = false;
    }
    if (!any) continue;
    static const std::vector<std::pair<std::size_t, double>> none{{0, 0.0}};
    const double r0 = rij[axes_[0].cart], r1 = dims_ > 1 ? rij[axes_[1].cart] : 0, r2 = dims_ > 2 ? rij[axes_[2].cart] : 0;
    const auto& h0 = hits[0].hits;
    const auto& h1 = dims_ > 1 ? hits[1].hits : none;
    const auto& h2 = dims_ > 2 ? hits[2].hits : none;
    for (const auto& [k2, a2] : h2)
      for (const auto& [k1, a1] : h1)
        for (const auto& [k0, a0] : h0) {
          const double B = a0 * r0 + a1 * r1 + a2 * r2, C = a0 * a0 + a1 * a1 + a2 * a2;
          const double wgt = kernel_.line_integral(A, B, C);
          if (wgt > 0) f(k0 * stride_[0] + k1 * stride_[1] + k2 * stride_[2], wgt * inv_cross);
        }
  }
}

namespace {

// R T R^T: a Cartesian tensor in the local (r, phi, z) basis at angle phi.
void tensor_to_cylindrical(const double* t, double cp, double sp, double* out) {
  const double R[3][3] = {{cp, sp, 0}, {-sp, cp, 0}, {0, 0, 1}};
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) {
      double s = 0;
      for (int k = 0; k < 3; ++k)
        for (int l = 0; l < 3; ++l) s += R[a][k] * t[3 * k + l] * R[b][l];
      out[3 * a + b] = s;
    }
}

}  // namespace

// Particles, with their contact numbers and fabric (sum over contacts of n (x) n) deposited in the
// same pass. A contact with a ghost partner counts for the ghost, deposited at its image
// position: the same point as the partner's own image there.
void CoarseGraining::add_particles(const Simulation& sim, const std::vector<double>& contacts,
                                   const std::vector<double>& fabric, std::vector<double>& raw) const {
  const Particles& p = sim.particles();
  const PeriodicCell& cell = sim.cell();
  const bool cyl = def_.coordinates == Coordinates::rz;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const bool owned = i < p.n_owned;
    if (!owned && contacts[i] == 0) continue;
    const double m = p.mass[i], r = p.radius[i], vol = 4.0 / 3.0 * kPi * r * r * r;
    double cp = 1, sp = 0;
    if (cyl) {
      const double dx = p.x[i].x - def_.axis_x, dy = p.x[i].y - def_.axis_y, rr = std::hypot(dx, dy);
      if (rr > 0) { cp = dx / rr; sp = dy / rr; }
    }
    double fab[9];
    if (cyl) tensor_to_cylindrical(&fabric[9 * i], cp, sp, fab);
    else std::copy(&fabric[9 * i], &fabric[9 * i] + 9, fab);
    const double z = contacts[i];
    deposit_point(sim, p.x[i], [&](std::size_t node, double psi, Image im) {
      double* o = raw.data() + node * kRaw;
      if (z != 0) {
        o[kZ] += psi * z;
        for (int c = 0; c < 9; ++c) o[kFabric + c] += psi * fab[c];
      }
      if (!owned) return;
      const Vec3 v = cyl ? to_cylindrical(p.v[i], cp, sp) : cell.image_velocity(p.v[i], im);
      o[kN] += psi;
      o[kRho] += psi * m;
      o[kPhi] += psi * vol;
      for (int a = 0; a < 3; ++a) {
        o[kMom + a] += psi * m * v[a];
        for (int b = 0; b < 3; ++b) o[kMvv + 3 * a + b] += psi * m * v[a] * v[b];
      }
    });
  }
}

// Contact stress along each branch; returns per local particle (owned and ghosts) its contact
// count and fabric sum for add_particles.
void CoarseGraining::add_contacts(const Simulation& sim, std::vector<double>& contacts, std::vector<double>& fabric,
                                  std::vector<double>& raw) const {
  const Particles& p = sim.particles();
  const bool cyl = def_.coordinates == Coordinates::rz;
  contacts.assign(p.size(), 0.0);
  fabric.assign(9 * p.size(), 0.0);
  for (const Simulation::ContactRecord& c : sim.recorded_contacts()) {
    const Vec3 xi = p.x[c.i];
    double cp = 1, sp = 0;
    if (cyl) {
      const Vec3 mid = xi - 0.5 * c.branch;
      const double dx = mid.x - def_.axis_x, dy = mid.y - def_.axis_y, rr = std::hypot(dx, dy);
      if (rr > 0) { cp = dx / rr; sp = dy / rr; }
    }
    const Vec3 r = cyl ? to_cylindrical(c.branch, cp, sp) : c.branch, f = cyl ? to_cylindrical(c.force, cp, sp) : c.force;
    double t[9];
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) t[3 * a + b] = r[a] * f[b];
    deposit_segment(sim, xi, c.branch, [&](std::size_t node, double w) {
      double* o = raw.data() + node * kRaw + kContact;
      for (int k = 0; k < 9; ++k) o[k] += w * t[k];
    });
    const Vec3 n = (1.0 / norm(c.branch)) * c.branch;
    for (std::uint32_t a : {c.i, c.j}) {
      contacts[a] += 1;
      for (int u = 0; u < 3; ++u)
        for (int v = 0; v < 3; ++v) fabric[9 * a + 3 * u + v] += n[u] * n[v];
    }
  }
}

Raw CoarseGraining::evaluate(const Simulation& sim) const {
  const PeriodicCell& cell = sim.cell();
  for (int a = 0; a < dims_; ++a) {
    const Axis& ax = axes_[a];
    if (ax.cart < 0) continue;
    if (ax.periodic_box && !cell.periodic(ax.cart))
      throw std::invalid_argument(std::string("cg '") + def_.name + "': axis " + "xyz"[ax.cart] +
                                  " is not periodic: give its node range (" + "xyz"[ax.cart] + "_min, " + "xyz"[ax.cart] + "_max)");
    if (ax.cart == 1 && cell.periodic(1) && kernel_.cutoff() >= cell.length().y)
      throw std::invalid_argument("cg '" + def_.name + "': kernel cut-off " + std::to_string(kernel_.cutoff()) +
                                  " must be smaller than the box height " + std::to_string(cell.length().y));
  }
  Raw raw;
  raw.v.assign(nodes_ * kRaw, 0.0);
  raw.box = cell.length();
  raw.step = sim.step_count();
  raw.time = sim.time();
  std::vector<double> contacts, fabric;
  add_contacts(sim, contacts, fabric, raw.v);
  add_particles(sim, contacts, fabric, raw.v);
  const Domain& dom = sim.domain();
  if (dom.parallel()) {
    const std::size_t chunk = 1 << 26;
    for (std::size_t k = 0; k < raw.v.size(); k += chunk)
      dom.sum_in_place(raw.v.data() + k, static_cast<int>(std::min(chunk, raw.v.size() - k)));
  }
  return raw;
}

std::vector<double> CoarseGraining::snapshot_values(const Raw& raw) const {
  std::vector<double> out(nodes_ * kValues, 0.0);
  for (std::size_t k = 0; k < nodes_; ++k) {
    const double* r = raw.v.data() + k * kRaw;
    double* o = out.data() + k * kValues;
    const double n = r[kN], rho = r[kRho];
    o[0] = n;
    o[1] = rho;
    o[2] = r[kPhi];
    Vec3 V;
    for (int a = 0; a < 3; ++a) {
      o[3 + a] = r[kMom + a];
      V[a] = rho > 0 ? r[kMom + a] / rho : 0.0;
      o[6 + a] = V[a];
    }
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) {
        const double kin = r[kMvv + 3 * a + b] - rho * V[a] * V[b];
        const double con = r[kContact + 3 * a + b];
        o[9 + 3 * a + b] = kin;
        o[18 + 3 * a + b] = con;
        o[27 + 3 * a + b] = kin + con;
        o[37 + 3 * a + b] = n > 0 ? r[kFabric + 3 * a + b] / n : 0.0;
      }
    o[36] = n > 0 ? r[kZ] / n : 0.0;
  }
  return out;
}

std::size_t CoarseGraining::accumulator_size() const { return nodes_ * kValues; }

void CoarseGraining::accumulate(const Raw& raw) {
  const std::vector<double> v = snapshot_values(raw);
  State& s = state_;
  if (s.samples == 0) {
    s.mean.assign(v.size(), 0.0);
    s.m2.assign(v.size(), 0.0);
    s.first_step = raw.step;
    s.first_time = raw.time;
    s.box_sum = {};
  }
  ++s.samples;
  const double inv_n = 1.0 / s.samples;
  for (std::size_t k = 0; k < v.size(); ++k) {
    const double d = v[k] - s.mean[k];
    s.mean[k] += d * inv_n;
    s.m2[k] += d * (v[k] - s.mean[k]);
  }
  s.box_sum += raw.box;
  s.last_step = raw.step;
  s.last_time = raw.time;
}

// Velocity gradients by finite differences on the node grid, symmetrised.
std::vector<double> CoarseGraining::strain_rate(const std::vector<double>& vel, const PeriodicCell& cell,
                                                const Vec3& box) const {
  std::vector<double> D(nodes_ * 9, 0.0);
  if (dims_ == 0) return D;
  const bool cyl = def_.coordinates == Coordinates::rz;
  bool x_resolved = false;
  for (int a = 0; a < dims_; ++a) x_resolved |= axes_[a].cart == 0;
  for (std::size_t k = 0; k < nodes_; ++k) {
    double G[3][3] = {};  // G[a][b] = d V_a / d (axis b); Cartesian b, or (r, ., z) for rz
    std::size_t idx[3];
    for (int a = 0; a < dims_; ++a) idx[a] = (k / stride_[a]) % axes_[a].n;
    for (int a = 0; a < dims_; ++a) {
      const Axis& ax = axes_[a];
      const int n = ax.n, i = static_cast<int>(idx[a]);
      if (n < 2) continue;
      const double h = axis_h(a, box);
      // Wrap across periodic faces; across a Lees-Edwards y face only for a grid without x (the
      // neighbour across it is shifted in x), taking the velocity jump into account.
      const bool wrap = ax.periodic_box && !(ax.cart == 1 && cell.lees_edwards() && x_resolved);
      auto value_at = [&](int j) {
        int image = 0;
        if (j < 0) { j += n; image = -1; }
        if (j >= n) { j -= n; image = 1; }
        const std::size_t node = k + (static_cast<long>(j) - i) * static_cast<long>(stride_[a]);
        Vec3 v{vel[node * 3], vel[node * 3 + 1], vel[node * 3 + 2]};
        if (ax.cart == 1 && image != 0) v = cell.image_velocity(v, Image{0, static_cast<std::int8_t>(image), 0, 0});
        return v;
      };
      Vec3 dv;
      if (wrap) dv = (0.5 / h) * (value_at(i + 1) - value_at(i - 1));
      else if (i == 0) dv = (1.0 / h) * (value_at(1) - value_at(0));
      else if (i == n - 1) dv = (1.0 / h) * (value_at(n - 1) - value_at(n - 2));
      else dv = (0.5 / h) * (value_at(i + 1) - value_at(i - 1));
      const int b = cyl ? (a == 0 ? 0 : 2) : ax.cart;
      for (int c = 0; c < 3; ++c) G[c][b] = dv[c];
    }
    double* o = D.data() + k * 9;
    if (cyl) {
      const double r = axes_[0].lo + (idx[0] + 0.5) * axis_h(0, box);
      const double vr = vel[k * 3], vp = vel[k * 3 + 1];
      double S[3][3] = {};
      S[0][0] = G[0][0];
      S[1][1] = vr / r;
      S[2][2] = G[2][2];
      S[0][1] = S[1][0] = 0.5 * (G[1][0] - vp / r);
      S[0][2] = S[2][0] = 0.5 * (G[0][2] + G[2][0]);
      S[1][2] = S[2][1] = 0.5 * G[1][2];
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) o[3 * a + b] = S[a][b];
    } else {
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) o[3 * a + b] = 0.5 * (G[a][b] + G[b][a]);
    }
  }
  return D;
}

Fields CoarseGraining::result(const PeriodicCell& cell) const {
  const State& s = state_;
  if (s.samples == 0) throw std::logic_error("cg '" + def_.name + "': no samples to average");
  Fields f;
  f.nodes = nodes_;
  f.samples = s.samples;
  const Vec3 box = (1.0 / s.samples) * s.box_sum;
  for (int a = dims_ - 1; a >= 0; --a) f.shape.push_back(axes_[a].n);
  if (dims_ == 0) f.shape.push_back(1);
  for (int a = 0; a < dims_; ++a) {
    const double lo = axis_lo(a, box), h = axis_h(a, box);
    std::vector<double> c(axes_[a].n);
    for (int i = 0; i < axes_[a].n; ++i) c[i] = lo + (i + 0.5) * h;
    f.coords.push_back(c);
    f.coord_names.push_back(axes_[a].cart < 0 ? "r" : std::string(1, "xyz"[axes_[a].cart]));
  }
  int offset = 0;
  for (const FieldSpec& spec : snapshot_fields()) {
    std::vector<double> m(nodes_ * spec.components), e(nodes_ * spec.components);
    for (std::size_t k = 0; k < nodes_; ++k)
      for (int c = 0; c < spec.components; ++c) {
        const std::size_t src = k * kValues + offset + c;
        m[k * spec.components + c] = s.mean[src];
        e[k * spec.components + c] =
            s.samples > 1 ? std::sqrt(s.m2[src] / (s.samples - 1) / s.samples) : std::nan("");
      }
    f.names.push_back(spec.name);
    f.components.push_back(spec.components);
    f.mean.push_back(std::move(m));
    f.error.push_back(std::move(e));
    offset += spec.components;
  }
  auto field = [&](const char* name) -> const std::vector<double>& {
    for (std::size_t q = 0; q < f.names.size(); ++q)
      if (f.names[q] == name) return f.mean[q];
    throw std::logic_error(name);
  };
  const std::vector<double> D = strain_rate(field("velocity"), cell, box);
  const std::vector<double>& sigma = field("stress");
  std::vector<double> p(nodes_), tau(nodes_), mu(nodes_), rate(nodes_), I(nodes_), ps(nodes_);
  for (std::size_t k = 0; k < nodes_; ++k) {
    const double* S = sigma.data() + 9 * k;
    const double* d = D.data() + 9 * k;
    p[k] = (S[0] + S[4] + S[8]) / 3;
    const double trd = (d[0] + d[4] + d[8]) / 3;
    double ss = 0, dd = 0;
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) {
        const double sd = S[3 * a + b] - (a == b ? p[k] : 0.0), dv = d[3 * a + b] - (a == b ? trd : 0.0);
        ss += sd * sd;
        dd += dv * dv;
      }
    tau[k] = std::sqrt(0.5 * ss);
    mu[k] = p[k] > 0 ? tau[k] / p[k] : std::nan("");
    rate[k] = std::sqrt(2 * dd);
    I[k] = p[k] > 0 ? rate[k] * def_.mean_diameter / std::sqrt(p[k] / def_.particle_density) : std::nan("");
    ps[k] = p[k] * def_.mean_diameter / def_.stiffness;
  }
  const std::vector<std::vector<double>> derived = {D, p, tau, mu, rate, I, ps};
  for (std::size_t q = 0; q < derived.size(); ++q) {
    f.names.push_back(derived_fields()[q].name);
    f.components.push_back(derived_fields()[q].components);
    f.mean.push_back(derived[q]);
    f.error.emplace_back();
  }
  return f;
}

// --- output ---------------------------------------------------------------------------------

namespace {

std::string window_group(const std::string& name, long index) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "%04ld", index);
  return "/cg/" + name + "/" + buf;
}

std::string base_of(const std::string& path) {
  const std::size_t slash = path.find_last_of('/');
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

}  // namespace

void CoarseGraining::write(RunFile& file, const PeriodicCell& cell) {
  const Fields f = result(cell);
  const std::string g = window_group(def_.name, written_);
  const State& s = state_;
  std::string units;
  for (const auto* list : {&snapshot_fields(), &derived_fields()})
    for (const FieldSpec& spec : *list) units += std::string(units.empty() ? "" : "; ") + spec.name + ": " + spec.units;
  file.write_attributes(g,
                        {{"width", def_.width}, {"cutoff", def_.coordinates == Coordinates::zero_d ? 0.0 : kernel_.cutoff()},
                         {"interval_steps", static_cast<double>(def_.interval)},
                         {"window_evaluations", static_cast<double>(def_.window)},
                         {"samples", static_cast<double>(s.samples)},
                         {"first_step", static_cast<double>(s.first_step)}, {"last_step", static_cast<double>(s.last_step)},
                         {"first_time", s.first_time}, {"last_time", s.last_time},
                         {"angle", def_.angle}, {"axis_x", def_.axis_x}, {"axis_y", def_.axis_y},
                         {"quadrature_points", static_cast<double>(def_.quadrature_points)}},
                        {{"coordinates", name_of(def_.coordinates)}, {"kernel", name_of(def_.kernel)},
                         {"units", units},
                         {"stress_convention", "compressive positive; [a][b] = sum r_a f_b; rz: (r, phi, z) basis"},
                         {"error", "standard error of the mean over samples (independent samples assumed)"}});
  for (std::size_t a = 0; a < f.coords.size(); ++a) file.write_array(g + "/" + f.coord_names[a], f.coords[a]);
  for (std::size_t q = 0; q < f.names.size(); ++q) {
    std::vector<std::size_t> shape = f.shape;
    if (f.components[q] > 1) shape.push_back(f.components[q]);
    file.write_distributed(g + "/" + f.names[q], shape, f.mean[q]);
    if (!f.error[q].empty()) file.write_distributed(g + "/" + f.names[q] + "_err", shape, f.error[q]);
  }
  ++written_;
  write_xdmf(file, f);
  file.flush();
}

// ParaView: one temporal collection over the windows written so far, fields on their grid
// (2-D and 3-D grids and rz; profiles and 0-D are for the Python reader).
void CoarseGraining::write_xdmf(const RunFile& file, const Fields& f) const {
  if (dims_ < 2 || file.rank() != 0) return;
  std::string path = file.path();
  if (path.size() > 3 && path.substr(path.size() - 3) == ".h5") path.resize(path.size() - 3);
  path += "_cg_" + def_.name + ".xdmf";
  std::ostringstream dims_s, origin, step;
  origin.precision(15);
  step.precision(15);
  for (std::size_t a = 0; a < f.shape.size(); ++a) dims_s << (a ? " " : "") << f.shape[a];
  // Slowest first, like the data: (z, y, x) or (z, r).
  for (int a = static_cast<int>(f.coords.size()) - 1; a >= 0; --a) {
    const auto& c = f.coords[a];
    origin << c[0] << (a ? " " : "");
    step << (c.size() > 1 ? c[1] - c[0] : 1.0) << (a ? " " : "");
  }
  const std::string topo = dims_ == 3 ? "3DCoRectMesh" : "2DCoRectMesh", geo = dims_ == 3 ? "ORIGIN_DXDYDZ" : "ORIGIN_DXDY";
  std::ostringstream x;
  x << "<?xml version=\"1.0\" ?>\n<Xdmf Version=\"3.0\">\n<Domain>\n"
    << "<Grid Name=\"cg_" << def_.name << "\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
  const std::string h5 = base_of(file.path());
  for (long w = 0; w < written_; ++w) {
    const std::string g = window_group(def_.name, w);
    x << "<Grid Name=\"window" << w << "\" GridType=\"Uniform\">\n<Time Value=\"" << w << "\"/>\n"
      << "<Topology TopologyType=\"" << topo << "\" Dimensions=\"" << dims_s.str() << "\"/>\n"
      << "<Geometry GeometryType=\"" << geo << "\">\n"
      << "<DataItem Format=\"XML\" Dimensions=\"" << dims_ << "\">" << origin.str() << "</DataItem>\n"
      << "<DataItem Format=\"XML\" Dimensions=\"" << dims_ << "\">" << step.str() << "</DataItem>\n</Geometry>\n";
    for (std::size_t q = 0; q < f.names.size(); ++q) {
      const int nc = f.components[q];
      const char* type = nc == 1 ? "Scalar" : nc == 3 ? "Vector" : "Tensor";
      x << "<Attribute Name=\"" << f.names[q] << "\" AttributeType=\"" << type << "\" Center=\"Node\">\n"
        << "<DataItem Format=\"HDF\" NumberType=\"Float\" Precision=\"8\" Dimensions=\"" << dims_s.str();
      if (nc > 1) x << ' ' << nc;
      x << "\">" << h5 << ":" << g << "/" << f.names[q]
        << "</DataItem>\n</Attribute>\n";
    }
    x << "</Grid>\n";
  }
  x << "</Grid>\n</Domain>\n</Xdmf>\n";
  std::ofstream out(path);
  out << x.str();
  if (!out) std::fprintf(stderr, "rheodem: cannot write %s\n", path.c_str());
}

// --- live observer --------------------------------------------------------------------------

Observer::Observer(Definition def, std::shared_ptr<RunFile> file, long phase_start_step)
    : cg_(std::move(def)), file_(std::move(file)), phase_start_(phase_start_step) {
  interval = cg_.definition().interval;
}

void Observer::observe(const Simulation& sim) {
  if (sim.step_count() - phase_start_ < cg_.definition().start_step) return;
  const auto t0 = std::chrono::steady_clock::now();
  cg_.accumulate(cg_.evaluate(sim));
  const long window = cg_.definition().window;
  if (window > 0 && cg_.state().samples >= window) {
    write_window(sim);
    cg_.reset();
  }
  seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ++evaluations_;
}

void Observer::finish(const Simulation& sim) {
  if (file_ && cg_.state().samples > 0) cg_.write(*file_, sim.cell());
}

void Observer::write_window(const Simulation& sim) {
  if (keep_windows_) written_.push_back({cg_.state(), sim.cell().state()});
  if (file_) cg_.write(*file_, sim.cell());
}

}  // namespace rheodem::cg
