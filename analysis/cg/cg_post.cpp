#include "analysis/cg/cg_post.hpp"

#include <hdf5.h>

#include <memory>
#include <stdexcept>

#include "analysis/cg/cg.hpp"
#include "analysis/output/run_file.hpp"

namespace rheodem::cg {

namespace {

// Read-only access to the stored snapshots (every rank reads them whole; the Simulation keeps
// what lies in its sub-box).
class SnapshotReader {
 public:
  explicit SnapshotReader(const std::string& path) : path_(path) {
    file_ = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    if (file_ < 0) throw std::runtime_error("cannot open run file '" + path + "' for reading");
    if (H5Lexists(file_, "snapshots", H5P_DEFAULT) <= 0) throw std::runtime_error(path + ": no /snapshots group");
    const hid_t g = H5Gopen2(file_, "snapshots", H5P_DEFAULT);
    H5G_info_t info;
    H5Gget_info(g, &info);
    for (hsize_t k = 0; k < info.nlinks; ++k) {
      char name[64];
      H5Lget_name_by_idx(g, ".", H5_INDEX_NAME, H5_ITER_INC, k, name, sizeof name, H5P_DEFAULT);
      names_.emplace_back(name);
    }
    H5Gclose(g);
  }
  ~SnapshotReader() { if (file_ >= 0) H5Fclose(file_); }
  SnapshotReader(const SnapshotReader&) = delete;
  SnapshotReader& operator=(const SnapshotReader&) = delete;

  const std::vector<std::string>& names() const { return names_; }

  struct Snapshot {
    long step = 0;
    double time = 0, shear_offset = 0;
    Vec3 box;
    std::vector<std::int64_t> id;
    std::vector<int> species;
    std::vector<double> radius;
    std::vector<Vec3> x, v, w;
  };

  Snapshot read(const std::string& name) const {
    const std::string g = "/snapshots/" + name;
    Snapshot s;
    const hid_t grp = H5Gopen2(file_, g.c_str(), H5P_DEFAULT);
    if (grp < 0) fail(g);
    std::int64_t step = 0;
    double box[3];
    attribute(grp, "step", H5T_NATIVE_INT64, &step, g);
    attribute(grp, "time", H5T_NATIVE_DOUBLE, &s.time, g);
    attribute(grp, "box_length", H5T_NATIVE_DOUBLE, box, g);
    attribute(grp, "shear_offset", H5T_NATIVE_DOUBLE, &s.shear_offset, g);
    H5Gclose(grp);
    s.step = step;
    s.box = {box[0], box[1], box[2]};
    const std::size_t n = rows(g + "/id");
    s.id.resize(n);
    s.species.resize(n);
    s.radius.resize(n);
    s.x.resize(n);
    s.v.resize(n);
    s.w.resize(n);
    dataset(g + "/id", H5T_NATIVE_INT64, s.id.data());
    dataset(g + "/species", H5T_NATIVE_INT, s.species.data());
    dataset(g + "/radius", H5T_NATIVE_DOUBLE, s.radius.data());
    dataset(g + "/position", H5T_NATIVE_DOUBLE, s.x.data());
    dataset(g + "/velocity", H5T_NATIVE_DOUBLE, s.v.data());
    dataset(g + "/angular_velocity", H5T_NATIVE_DOUBLE, s.w.data());
    return s;
  }

 private:
  [[noreturn]] void fail(const std::string& what) const { throw std::runtime_error(path_ + ": cannot read " + what); }
  void attribute(hid_t grp, const char* name, hid_t type, void* out, const std::string& g) const {
    const hid_t a = H5Aopen(grp, name, H5P_DEFAULT);
    if (a < 0 || H5Aread(a, type, out) < 0) fail(g + " attribute " + name);
    H5Aclose(a);
  }
  std::size_t rows(const std::string& d) const {
    const hid_t ds = H5Dopen2(file_, d.c_str(), H5P_DEFAULT);
    if (ds < 0) fail(d);
    const hid_t space = H5Dget_space(ds);
    hsize_t dims[2] = {0, 0};
    H5Sget_simple_extent_dims(space, dims, nullptr);
    H5Sclose(space);
    H5Dclose(ds);
    return dims[0];
  }
  void dataset(const std::string& d, hid_t type, void* out) const {
    const hid_t ds = H5Dopen2(file_, d.c_str(), H5P_DEFAULT);
    if (ds < 0 || H5Dread(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, out) < 0) fail(d);
    H5Dclose(ds);
  }
  std::string path_;
  hid_t file_ = -1;
  std::vector<std::string> names_;
};

struct KeepForces : rheodem::Observer {  // makes initialise() keep its pair forces
  KeepForces() { interval = 1; }
  bool wants_pair_forces() const override { return true; }
  void observe(const Simulation&) override {}
};

}  // namespace

PostprocessResult postprocess(const std::string& run_file, const SnapshotScene& scene, const std::string& out_file,
                              const std::string& config_toml, const std::map<std::string, std::string>& build_info,
                              MPI_Comm comm, Domain domain) {
  if (scene.cg.empty()) throw std::runtime_error("the config has no [cg.NAME] table: nothing to coarse-grain");
  PostprocessResult result;
  SnapshotReader reader(run_file);
  if (reader.names().empty()) throw std::runtime_error(run_file + ": no snapshots stored (output.snapshot_strain = 0?)");
  std::vector<CoarseGraining> cgs;
  for (const Definition& d : scene.cg) cgs.emplace_back(d);
  RunFile out(out_file, comm, config_toml, build_info);
  long first_step = -1;
  for (const std::string& name : reader.names()) {
    const SnapshotReader::Snapshot s = reader.read(name);
    if (first_step < 0) first_step = s.step;
    Particles p;
    for (std::size_t i = 0; i < s.id.size(); ++i) p.add(s.id[i], s.radius[i], scene.density, s.x[i], s.v[i], s.w[i], s.species[i]);
    PeriodicCell cell(s.box, {true, true, true});
    cell.enable_lees_edwards(scene.shear_rate, s.shear_offset);
    Simulation sim(std::move(p), cell, scene.contact, scene.dt, scene.skin, domain);
    sim.add_observer(std::make_shared<KeepForces>());
    sim.initialise();
    ++result.snapshots_read;
    for (CoarseGraining& g : cgs) {
      if (s.step - first_step < g.definition().start_step) continue;
      Raw raw = g.evaluate(sim);
      raw.step = s.step;
      raw.time = s.time;
      g.accumulate(raw);
      ++result.samples;
      if (g.definition().window > 0 && g.state().samples >= g.definition().window) {
        g.write(out, sim.cell());
        g.reset();
      }
    }
    if (&name == &reader.names().back())
      for (CoarseGraining& g : cgs)
        if (g.state().samples > 0) g.write(out, sim.cell());
  }
  out.write_attributes("/cg", {{"snapshots_read", static_cast<double>(result.snapshots_read)}},
                       {{"source", run_file},
                        {"contact_forces", "re-evaluated from the snapshots with empty contact histories: no tangential "
                                           "spring force (see analysis/cg/cg_post.hpp)"}});
  return result;
}

}  // namespace rheodem::cg
