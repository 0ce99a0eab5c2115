// Coarse graining (analysis/cg/cg.hpp), serial: kernel normalisation, the branch line integral
// against an independent fine quadrature, mass conservation across periodic and Lees-Edwards
// faces, the 0-D stress against the engine's whole-box stress, the 3-D field's average against
// it too, the velocity profile and strain rate of a sheared box, coordination and fabric, and
// config errors. The 2-rank comparison is in test_cg_parallel.cpp.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "core/config.hpp"
#include "tests/cg_scene.hpp"

using namespace rheodem;
using namespace rheodem::cg_test;
using cg::Coordinates;
using cg::KernelShape;

namespace {

// The kernels written out again, independently of analysis/cg/cg.cpp's normalisation constants:
// the normalisation is found numerically in KernelsIntegrateToOne.
double shape_value(KernelShape k, double w, double r) {
  if (k == KernelShape::gaussian) return r < 3 * w ? std::exp(-r * r / (2 * w * w)) : 0.0;
  const double q = r / w;
  return q < 1 ? (1 + 3 * q) * std::pow(1 - q, 3) : 0.0;
}

// Integral of shape_value over R^dims by the midpoint rule in r (fine enough for 1e-10).
double shape_integral(KernelShape k, double w, int dims) {
  const double c = k == KernelShape::gaussian ? 3 * w : w;
  const int n = 200000;
  double s = 0;
  for (int i = 0; i < n; ++i) {
    const double r = (i + 0.5) * c / n;
    const double jac = dims == 1 ? 2.0 : dims == 2 ? 2 * std::numbers::pi * r : 4 * std::numbers::pi * r * r;
    s += jac * shape_value(k, w, r);
  }
  return s * c / n;
}

double max_abs(const std::vector<double>& v) {
  double m = 0;
  for (double x : v) m = std::max(m, std::abs(x));
  return m;
}

}  // namespace

TEST(CoarseGraining, KernelsIntegrateToOne) {
  for (KernelShape k : {KernelShape::gaussian, KernelShape::lucy})
    for (int dims = 1; dims <= 3; ++dims) {
      const double w = 0.7;
      const cg::Kernel kernel(k, w, dims);
      const double integral = shape_integral(k, w, dims) * kernel.value(0) / shape_value(k, w, 0);
      EXPECT_NEAR(integral, 1.0, 1e-9) << cg::name_of(k) << " in " << dims << " dimensions";
    }
}

// For one contact in a large box: the contact-stress field at every node of a 3-D grid and a 1-D
// profile against an independent midpoint quadrature of the kernel along the branch (50000
// points). Gaussian: exact (erf); Lucy: 8-point Gauss-Legendre over the part inside the cut-off.
TEST(CoarseGraining, ContactStressIsTheLineIntegralOfTheKernel) {
  for (KernelShape k : {KernelShape::gaussian, KernelShape::lucy}) {
    Particles p;
    const Vec3 xa{4.1, 3.9, 4.2}, branch{0.55, -0.5, 0.3};  // |branch| = 0.8 < r_a + r_b = 0.9
    p.add(0, 0.45, 1.0, xa);
    p.add(1, 0.45, 1.0, xa - branch);
    Simulation sim(p, PeriodicCell({8, 8, 8}, {true, true, true}), frictional(), contact_time() / 50, 0.1);
    const double w = k == KernelShape::gaussian ? 0.4 : 1.1;
    const cg::Definition d3 = definition(Coordinates::xyz, k, w, {16, 16, 16});
    const cg::Definition d1 = definition(Coordinates::y, k, w, {1, 40, 1});
    Recorder rec({d3, d1}, 1000000);
    sim.add_observer(std::shared_ptr<Recorder>(&rec, [](Recorder*) {}));
    sim.initialise();
    const auto contacts = sim.recorded_contacts();
    ASSERT_EQ(contacts.size(), 1u);
    const Vec3 f = contacts[0].force, r = contacts[0].branch;
    ASSERT_GT(norm(f), 0);
    // The contact's two ends, in the order of the record (i: the particle whose pair list holds it).
    const Vec3 xi = sim.particles().x[contacts[0].i];
    const double norm3 = cg::Kernel(k, w, 3).value(0) / shape_value(k, w, 0);
    const double norm1 = cg::Kernel(k, w, 1).value(0) / shape_value(k, w, 0);
    for (int which = 0; which < 2; ++which) {
      const cg::CoarseGraining& g = rec.cgs[which];
      const cg::Raw raw = g.evaluate(sim);
      std::vector<double> ref(g.nodes()), got(g.nodes());
      const int M = 50000;
      const Vec3 mid = xi - 0.5 * r;
      const double reach = cg::Kernel(k, w, 3).cutoff() + 0.5 * norm(r);
      for (std::size_t node = 0; node < g.nodes(); ++node) {
        Vec3 at;
        if (which == 0) at = {(node % 16 + 0.5) * 0.5, (node / 16 % 16 + 0.5) * 0.5, (node / 256 + 0.5) * 0.5};
        else at = {0, (node + 0.5) * 0.2, 0};
        double s = 0;
        const double gap = which == 0 ? norm(at - mid) : std::abs(at.y - mid.y);
        for (int m = 0; m < M && gap < reach; ++m) {
          const Vec3 pt = xi - ((m + 0.5) / M) * r;
          const Vec3 dv = at - pt;
          const double dist = which == 0 ? norm(dv) : std::abs(dv.y);
          s += shape_value(k, w, dist);
        }
        ref[node] = s / M * (which == 0 ? norm3 : norm1 / 64.0) * r.x * f.y;
        got[node] = raw.v[node * cg::kRaw + cg::kContact + 1];  // [x][y] = r_x f_y
      }
      double worst = 0;
      for (std::size_t node = 0; node < g.nodes(); ++node) worst = std::max(worst, std::abs(got[node] - ref[node]));
      const double rel = worst / max_abs(ref);
      std::printf("line integral, %s kernel, %s: max error %.2e relative to the peak\n", cg::name_of(k),
                  which == 0 ? "3-D grid" : "1-D profile", rel);
      EXPECT_LT(rel, 1e-6) << cg::name_of(k);
    }
  }
}

// The integral of the density field over the nodes equals the total mass; the box is sheared
// (Lees-Edwards offset 0.3 L_x, growing) and particles sit near and across every face.
TEST(CoarseGraining, MassIntegralIncludesPeriodicAndLeesEdwardsImages) {
  Simulation sim = sheared_box(Domain{}, 1.0);
  std::vector<cg::Definition> defs = {
      definition(Coordinates::xyz, KernelShape::gaussian, 0.5, {16, 16, 16}),
      definition(Coordinates::xyz, KernelShape::lucy, 1.5, {16, 16, 16}),
      definition(Coordinates::y, KernelShape::gaussian, 0.5, {1, 32, 1}),
      definition(Coordinates::xy, KernelShape::lucy, 1.0, {16, 16, 1}),
      definition(Coordinates::z, KernelShape::gaussian, 0.3, {1, 1, 24})};
  auto rec = std::make_shared<Recorder>(defs, 25);
  sim.add_observer(rec);
  sim.run(50);
  double mass = 0;
  for (std::size_t i = 0; i < sim.particles().n_owned; ++i) mass += sim.particles().mass[i];
  // Tolerances: node sums of the kernels on these grids (h <= w for the Gaussian; the cut at 3w
  // is a jump of 1.1% of the peak, which is what limits the sum).
  const double tol[] = {2e-4, 1e-4, 2e-4, 1e-4, 2e-4};
  for (std::size_t k = 0; k < defs.size(); ++k)
    for (const cg::Raw& raw : rec->raws[k]) {
      const double m = integral(rec->cgs[k], raw, cg::kRho);
      std::printf("mass, %s %s w=%.2g: relative error %.2e\n", cg::name_of(defs[k].coordinates),
                  cg::name_of(defs[k].kernel), defs[k].width, m / mass - 1);
      EXPECT_NEAR(m / mass, 1.0, tol[k]) << cg::name_of(defs[k].coordinates) << " " << cg::name_of(defs[k].kernel);
    }
}

// Homogeneous periodic packing at rest on average: the 0-D CG stress is the engine's whole-box
// stress (kinetic and contact parts) to round-off; the spatial average of the 3-D field too (to
// the node-sum accuracy of the kernel); the 0-D coordination is 2 contacts / N and the trace of
// the fabric is the coordination.
TEST(CoarseGraining, StressMatchesEngineWholeBoxStress) {
  Simulation sim = sheared_box(Domain{}, 0.0, 7);
  std::vector<cg::Definition> defs = {definition(Coordinates::zero_d, KernelShape::gaussian, 1, {1, 1, 1}),
                                      definition(Coordinates::xyz, KernelShape::gaussian, 0.6, {16, 16, 16}),
                                      definition(Coordinates::y, KernelShape::lucy, 1.2, {1, 20, 1})};
  auto rec = std::make_shared<Recorder>(defs, 20);
  sim.add_observer(rec);
  sim.run(40);
  ASSERT_EQ(rec->engine.size(), 2u);
  for (std::size_t s = 0; s < rec->engine.size(); ++s) {
    const Measurement& m = rec->engine[s];
    const double scale = std::max(std::abs(m.pressure), 1e-300);
    for (std::size_t k = 0; k < defs.size(); ++k) {
      const cg::CoarseGraining& g = rec->cgs[k];
      const std::vector<double> v = g.snapshot_values(rec->raws[k][s]);
      const std::size_t per = v.size() / g.nodes();
      double kin[9] = {}, con[9] = {}, z = 0, fab_trace = 0, n_sum = 0;
      for (std::size_t node = 0; node < g.nodes(); ++node) {
        const double* o = v.data() + node * per;
        for (int c = 0; c < 9; ++c) { kin[c] += o[9 + c] / g.nodes(); con[c] += o[18 + c] / g.nodes(); }
        z += o[36] * o[0];
        n_sum += o[0];
        fab_trace += (o[37] + o[41] + o[45]) * o[0];
      }
      double worst_c = 0, worst_k = 0;
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) {
          worst_c = std::max(worst_c, std::abs(con[3 * a + b] - m.contact_stress.m[a][b]) / scale);
          worst_k = std::max(worst_k, std::abs(kin[3 * a + b] - m.kinetic_stress.m[a][b]) / scale);
        }
      std::printf("stress vs engine, %s: contact %.2e, kinetic %.2e (relative to p)\n",
                  cg::name_of(defs[k].coordinates), worst_c, worst_k);
      EXPECT_NEAR(fab_trace / z, 1.0, 1e-12);
      if (defs[k].coordinates == Coordinates::zero_d) {
        EXPECT_LT(worst_c, 1e-12);
        EXPECT_LT(worst_k, 1e-12);
        EXPECT_NEAR(z / n_sum, m.coordination, 1e-12 * m.coordination);
      } else {
        // The kinetic stress about the local CG velocity is below the whole-box one (local means
        // absorb part of the fluctuation), so only the contact part is compared for grids.
        EXPECT_LT(worst_c, 2e-3) << cg::name_of(defs[k].coordinates);
      }
    }
  }
}

// A sheared gas (no overlaps, affine velocities): the y profile of V_x is the imposed linear
// profile, continuous across the Lees-Edwards faces, and the strain rate is the imposed one.
TEST(CoarseGraining, ShearedBoxGivesImposedProfileAndRate) {
  const double rate = 0.5;
  Packing gas = random_packing(2000, 2.0 / 3.0, 4.0 / 3.0, 1.0, 0.3, 5);
  for (std::size_t i = 0; i < gas.particles.n_owned; ++i)
    gas.particles.v[i] = {rate * (gas.particles.x[i].y - 0.5 * gas.box.y), 0, 0};
  PeriodicCell cell(gas.box, {true, true, true});
  cell.enable_lees_edwards(rate, 0.0);  // the insertion avoided overlaps with unshifted images only
  Simulation sim(std::move(gas.particles), cell, frictional(), contact_time() / 50, 0.1);
  sim.set_streaming_profile(rate);
  cg::Definition d = definition(Coordinates::y, KernelShape::gaussian, 1.0, {1, 20, 1});
  auto rec = std::make_shared<Recorder>(std::vector<cg::Definition>{d}, 10);
  sim.add_observer(rec);
  sim.run(50);
  const cg::Fields f = rec->cgs[0].result(sim.cell());
  const double Ly = sim.cell().length().y, y0 = 0.5 * Ly;
  auto field = [&](const std::string& name) {
    for (std::size_t q = 0; q < f.names.size(); ++q)
      if (f.names[q] == name) return f.mean[q];
    return std::vector<double>{};
  };
  const auto V = field("velocity"), D = field("strain_rate"), gd = field("shear_rate");
  double worst_v = 0, worst_rate = 0;
  for (std::size_t k = 0; k < f.nodes; ++k) {
    worst_v = std::max(worst_v, std::abs(V[3 * k] - rate * (f.coords[0][k] - y0)) / (rate * Ly));
    worst_v = std::max(worst_v, std::abs(V[3 * k + 1]) / (rate * Ly));
    worst_rate = std::max(worst_rate, std::abs(2 * D[9 * k + 1] / rate - 1));
    EXPECT_NEAR(D[9 * k + 1], D[9 * k + 3], 1e-15);  // symmetric
    worst_rate = std::max(worst_rate, std::abs(gd[k] / rate - 1));
  }
  std::printf("sheared gas: velocity profile max error %.2e of rate*L_y, strain rate max error %.2e\n", worst_v,
              worst_rate);
  EXPECT_LT(worst_v, 0.01);
  EXPECT_LT(worst_rate, 0.05);
}

// The (r, z) coordinates: the ring integral (angle * r dr dz) of the density is the mass of
// particles whose kernel stays inside the node range.
TEST(CoarseGraining, CylindricalMassIntegral) {
  Particles p;
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0, 1);
  double mass = 0;
  for (int i = 0; i < 40; ++i) {
    const double r = 2.5 + 4 * u(rng), phi = 2 * std::numbers::pi * u(rng), z = 2.5 + 5 * u(rng);
    p.add(i, 0.05, 1.0, {10 + r * std::cos(phi), 10 + r * std::sin(phi), z});
    mass += p.mass.back();
  }
  Simulation sim(p, PeriodicCell({20, 20, 10}, {true, true, true}), frictional(), contact_time() / 50, 0.1);
  cg::Definition d = definition(Coordinates::rz, KernelShape::gaussian, 0.4, {40, 1, 40});
  d.lo = {0, 0, 0};
  d.hi = {9, 0, 10};
  d.axis_x = d.axis_y = 10;
  auto rec = std::make_shared<Recorder>(std::vector<cg::Definition>{d}, 1);
  sim.add_observer(rec);
  sim.run(1);
  const cg::Raw& raw = rec->raws[0][0];
  double m = 0;
  const double hr = 9.0 / 40, hz = 10.0 / 40;
  for (int iz = 0; iz < 40; ++iz)
    for (int ir = 0; ir < 40; ++ir) m += raw.v[(iz * 40 + ir) * cg::kRaw + cg::kRho] * 2 * std::numbers::pi * (ir + 0.5) * hr * hr * hz;
  std::printf("rz mass: relative error %.2e\n", m / mass - 1);
  EXPECT_NEAR(m / mass, 1.0, 1e-3);
}

TEST(CoarseGraining, ConfigErrorsNameTheKey) {
  auto read = [](const std::string& toml) {
    Config c = Config::from_string(toml);
    return cg::read_definitions(c, 1, 1, 1);
  };
  auto message = [&](const std::string& toml) {
    try {
      read(toml);
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message("[cg.p]\ncoordinates = 'q'\nwidth = 1\n").find("cg.p.coordinates"), std::string::npos);
  EXPECT_NE(message("[cg.p]\ncoordinates = 'y'\n").find("cg.p.width"), std::string::npos);
  EXPECT_NE(message("[cg.p]\ncoordinates = 'y'\nwidth = -1\n").find("cg.p.width"), std::string::npos);
  EXPECT_NE(message("[cg.p]\ncoordinates = 'rz'\nwidth = 1\nr_max = 3\n").find("cg.p.z_min"), std::string::npos);
  EXPECT_NE(message("cg = 3\n").find("'cg'"), std::string::npos);
  const auto defs = read("[cg.a]\ncoordinates = 'xyz'\nkernel = 'lucy'\nwidth = 2\nnx = 4\nny = 5\nnz = 6\n[cg.b]\ncoordinates='0d'\n");
  ASSERT_EQ(defs.size(), 2u);
  EXPECT_EQ(defs[0].name, "a");
  EXPECT_EQ(defs[0].kernel, KernelShape::lucy);
  EXPECT_EQ(defs[0].nodes[2], 6);
  EXPECT_EQ(defs[1].coordinates, Coordinates::zero_d);
}
