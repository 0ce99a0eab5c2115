// Coarse graining on 2 ranks gives the serial fields (to 1e-12 relative) for every coordinate
// system, in a sheared Lees-Edwards box split across y and across x; the fields written with
// collective parallel HDF5 read back equal to the in-memory ones. Run with mpirun -np 2.
#include <gtest/gtest.h>
#include <hdf5.h>
#include <mpi.h>

#include <cmath>
#include <cstdio>
#include <functional>

#include "cases/scene_postprocess.hpp"
#include "analysis/output/run_file.hpp"
#include "tests/cg_scene.hpp"
#include "tests/expect_agree.hpp"

using namespace rheodem;
using namespace rheodem::cg_test;
using cg::Coordinates;
using cg::KernelShape;
using rheodem::test::Difference;
using rheodem::test::values_agree;

namespace {

int world_rank() { int r; MPI_Comm_rank(MPI_COMM_WORLD, &r); return r; }

std::vector<cg::Definition> all_definitions() {
  std::vector<cg::Definition> d = {definition(Coordinates::zero_d, KernelShape::gaussian, 1, {1, 1, 1}),
                                   definition(Coordinates::y, KernelShape::gaussian, 0.5, {1, 24, 1}),
                                   definition(Coordinates::x, KernelShape::lucy, 1.0, {12, 1, 1}),
                                   definition(Coordinates::xyz, KernelShape::gaussian, 0.5, {10, 10, 10}),
                                   definition(Coordinates::xz, KernelShape::lucy, 1.2, {8, 1, 8}),
                                   definition(Coordinates::rz, KernelShape::gaussian, 0.5, {10, 1, 10})};
  // The cylinder about the box centre, inside the box.
  d.back().lo = {0, 0, 0};
  d.back().hi = {3.5, 0, 8};
  d.back().axis_x = d.back().axis_y = 4;
  return d;
}

// Per-node blocks of snapshot values: field f's component c of node n at n * per + offset(f) + c.
struct ValueLayout {
  std::vector<int> field_of;   // per component slot
  std::vector<int> component;  // within its field
};
ValueLayout value_layout() {
  ValueLayout l;
  const auto& fields = cg::snapshot_fields();
  for (std::size_t f = 0; f < fields.size(); ++f)
    for (int c = 0; c < fields[f].components; ++c) {
      l.field_of.push_back(static_cast<int>(f));
      l.component.push_back(c);
    }
  return l;
}

// Allowed |parallel - serial| for every value: 1e-12 of the largest |value| of the same field
// component over the nodes, or, where that component is zero at every node, 1e-12 of the
// largest |value| of the whole field (a stray non-zero there is compared absolutely).
std::vector<double> allowed_differences(const std::vector<double>& ref, std::size_t nodes) {
  const ValueLayout l = value_layout();
  const std::size_t per = l.field_of.size();
  EXPECT_EQ(ref.size(), nodes * per);
  std::vector<double> component_scale(per, 0.0), field_scale(cg::snapshot_fields().size(), 0.0);
  for (std::size_t n = 0; n < nodes; ++n)
    for (std::size_t c = 0; c < per; ++c) component_scale[c] = std::max(component_scale[c], std::abs(ref[n * per + c]));
  for (std::size_t c = 0; c < per; ++c) field_scale[l.field_of[c]] = std::max(field_scale[l.field_of[c]], component_scale[c]);
  std::vector<double> allowed(ref.size());
  for (std::size_t k = 0; k < ref.size(); ++k) {
    const std::size_t c = k % per;
    allowed[k] = 1e-12 * (component_scale[c] > 0 ? component_scale[c] : field_scale[l.field_of[c]]);
  }
  return allowed;
}

std::function<std::string(std::size_t)> value_names(std::size_t nodes) {
  return [l = value_layout(), nodes](std::size_t k) {
    const std::size_t per = l.field_of.size(), c = k % per;
    return std::string(cg::snapshot_fields()[l.field_of[c]].name) + "[" + std::to_string(l.component[c]) +
           "] at node " + std::to_string(k / per) + " of " + std::to_string(nodes);
  };
}

void compare(std::array<int, 3> dims) {
  const auto defs = all_definitions();
  Simulation serial = sheared_box(Domain{}, 1.0);
  Simulation parallel = sheared_box(Domain(MPI_COMM_WORLD, dims), 1.0);
  auto rs = std::make_shared<Recorder>(defs, 10);
  auto rp = std::make_shared<Recorder>(defs, 10);
  serial.add_observer(rs);
  parallel.add_observer(rp);
  serial.initialise();
  parallel.initialise();
  rs->observe(serial);  // step 0: identical states, so any difference is the CG's
  rp->observe(parallel);
  serial.run(20);
  parallel.run(20);
  ASSERT_EQ(rs->raws[0].size(), 3u);
  for (std::size_t k = 0; k < defs.size(); ++k)
    for (std::size_t s = 0; s < rs->raws[k].size(); ++s) {
      const std::vector<double> a = rs->cgs[k].snapshot_values(rs->raws[k][s]);
      const std::vector<double> b = rp->cgs[k].snapshot_values(rp->raws[k][s]);
      ASSERT_EQ(a.size(), b.size());
      const std::vector<double> allowed = allowed_differences(a, rs->cgs[k].nodes());
      Difference d;
      EXPECT_TRUE(values_agree(std::string(cg::name_of(defs[k].coordinates)) + " evaluation " + std::to_string(s), a, b,
                               [&](std::size_t i) { return allowed[i]; }, value_names(rs->cgs[k].nodes()), &d));
      if (world_rank() == 0)
        std::printf("ranks %dx%dx%d, %s, evaluation %zu: max relative difference %.2e (of the component's scale)\n",
                    dims[0], dims[1], dims[2], cg::name_of(defs[k].coordinates), s, 1e-12 * d.largest_of_allowed);
    }
}

}  // namespace

TEST(CoarseGrainingParallel, TwoRanksSplitAcrossYGiveSerialFields) { compare({1, 2, 1}); }
TEST(CoarseGrainingParallel, TwoRanksSplitAcrossXGiveSerialFields) { compare({2, 1, 1}); }

TEST(CoarseGrainingParallel, WrittenFieldsReadBack) {
  Simulation sim = sheared_box(Domain(MPI_COMM_WORLD, {1, 2, 1}), 1.0);
  cg::Definition d = definition(Coordinates::xyz, KernelShape::gaussian, 0.5, {7, 9, 5});
  d.name = "grid";
  auto rec = std::make_shared<Recorder>(std::vector<cg::Definition>{d}, 5);
  sim.add_observer(rec);
  sim.run(10);
  const std::string path = "test_cg_parallel_out.h5";
  const cg::Fields f = rec->cgs[0].result(sim.cell());
  {
    RunFile file(path, MPI_COMM_WORLD, "", {});
    rec->cgs[0].write(file, sim.cell());
  }
  if (world_rank() == 0) {
    const hid_t h = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    ASSERT_GE(h, 0);
    for (const char* name : {"density", "stress", "velocity_err", "mu"}) {
      std::size_t q = 0;
      std::string base = name;
      const bool err = base.size() > 4 && base.substr(base.size() - 4) == "_err";
      if (err) base.resize(base.size() - 4);
      while (f.names[q] != base) ++q;
      const std::vector<double>& want = err ? f.error[q] : f.mean[q];
      std::vector<double> got(want.size());
      const hid_t ds = H5Dopen2(h, ("/cg/grid/0000/" + std::string(name)).c_str(), H5P_DEFAULT);
      ASSERT_GE(ds, 0) << name;
      const hid_t space = H5Dget_space(ds);
      hsize_t dims[4] = {};
      const int nd = H5Sget_simple_extent_dims(space, dims, nullptr);
      EXPECT_EQ(dims[0], 5u);  // z slowest
      EXPECT_EQ(dims[1], 9u);
      EXPECT_EQ(dims[2], 7u);
      EXPECT_EQ(nd, f.components[q] > 1 ? 4 : 3);
      ASSERT_GE(H5Dread(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, got.data()), 0);
      for (std::size_t k = 0; k < want.size(); ++k)
        if (!std::isnan(want[k])) {
          ASSERT_EQ(got[k], want[k]) << name << " value " << k;
        }
      H5Sclose(space);
      H5Dclose(ds);
    }
    double samples = 0;
    const hid_t g = H5Gopen2(h, "/cg/grid/0000", H5P_DEFAULT);
    const hid_t at = H5Aopen(g, "samples", H5P_DEFAULT);
    H5Aread(at, H5T_NATIVE_DOUBLE, &samples);
    EXPECT_EQ(samples, 2.0);
    H5Aclose(at);
    H5Gclose(g);
    H5Fclose(h);
    std::remove(path.c_str());
    std::remove("test_cg_parallel_out_cg_grid.xdmf");
    std::remove("test_cg_parallel_out.xdmf");
  }
}

// `rheodem cg` on stored snapshots reproduces the live kinematic and geometric fields (density,
// velocity, kinetic stress, coordination, fabric) of the same state; the contact stress is
// re-evaluated without tangential spring history (analysis/cg/cg_post.hpp), so it is not compared.
TEST(CoarseGrainingParallel, PostprocessingReproducesLiveKinematicFields) {
  const std::string run = "test_cg_post_run.h5", out = "test_cg_post_out.h5";
  SceneConfig scene;
  scene.contact = frictional();
  scene.particles.density = 1.0;
  scene.shear_rate = 1.0;
  scene.dt = contact_time() / 50;
  scene.skin = 0.1;
  scene.cg = {definition(Coordinates::y, KernelShape::gaussian, 0.5, {1, 16, 1}),
              definition(Coordinates::xyz, KernelShape::lucy, 1.2, {6, 6, 6})};
  scene.cg[0].name = "profile";
  scene.cg[1].name = "grid";
  Simulation sim = sheared_box(Domain(MPI_COMM_WORLD, {1, 2, 1}), 1.0);
  auto rec = std::make_shared<Recorder>(scene.cg, 30);
  sim.add_observer(rec);
  sim.run(30);
  {
    RunFile file(run, MPI_COMM_WORLD, "", {});
    const Particles& p = sim.particles();
    SnapshotView v{{p.id.data(), p.n_owned}, {p.species.data(), p.n_owned}, {p.radius.data(), p.n_owned},
                   {p.x.data(), p.n_owned}, {p.v.data(), p.n_owned}, {p.w.data(), p.n_owned},
                   sim.cell().length(), sim.cell().shear_offset()};
    file.write_snapshot(sim.step_count(), sim.time(), v);
  }
  const cg::PostprocessResult r =
      cg::postprocess(run, scene, out, "", {}, MPI_COMM_WORLD, Domain(MPI_COMM_WORLD, {2, 1, 1}));
  EXPECT_EQ(r.snapshots_read, 1);
  EXPECT_EQ(r.samples, 2);
  MPI_Barrier(MPI_COMM_WORLD);
  if (world_rank() == 0) {
    const hid_t h = H5Fopen(out.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    ASSERT_GE(h, 0);
    for (std::size_t k = 0; k < scene.cg.size(); ++k) {
      const cg::Fields live = rec->cgs[k].result(sim.cell());
      for (const char* name : {"density", "velocity", "kinetic_stress", "coordination", "fabric"}) {
        std::size_t q = 0;
        while (live.names[q] != name) ++q;
        std::vector<double> got(live.mean[q].size());
        const std::string path = "/cg/" + scene.cg[k].name + "/0000/" + name;
        const hid_t ds = H5Dopen2(h, path.c_str(), H5P_DEFAULT);
        ASSERT_GE(ds, 0) << path;
        ASSERT_GE(H5Dread(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, got.data()), 0);
        H5Dclose(ds);
        double scale = 0, diff = 0;
        for (std::size_t i = 0; i < got.size(); ++i) {
          scale = std::max(scale, std::abs(live.mean[q][i]));
          diff = std::max(diff, std::abs(got[i] - live.mean[q][i]));
        }
        EXPECT_LT(diff, 1e-11 * scale) << path;
      }
    }
    H5Fclose(h);
    for (const std::string& f : {run, out, std::string("test_cg_post_run.xdmf"), std::string("test_cg_post_out.xdmf"),
                                  std::string("test_cg_post_out_cg_grid.xdmf")})
      std::remove(f.c_str());
  }
}
