#include "analysis/output/checkpoint.hpp"

#include <fcntl.h>
#include <hdf5.h>
#include <unistd.h>

#include <algorithm>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <numbers>
#include <numeric>
#include <set>
#include <sstream>

#include "analysis/output/hdf5_handle.hpp"
#include "parallel/exchange.hpp"
#include "parallel/thread_team.hpp"

namespace rheodem {

using hdf5::Handle;

namespace {

const char* const kFormat = "rheodem checkpoint";

// ---------------------------------------------------------------------------------------------
// MPI: gather this rank's rows to rank 0, scatter or broadcast them back on reading.

template <class T>
MPI_Datatype mpi_type();
template <> MPI_Datatype mpi_type<double>() { return MPI_DOUBLE; }
template <> MPI_Datatype mpi_type<std::int64_t>() { return MPI_INT64_T; }
template <> MPI_Datatype mpi_type<int>() { return MPI_INT; }
template <> MPI_Datatype mpi_type<std::uint32_t>() { return MPI_UINT32_T; }

// Scalars per element of T when sent over MPI (Vec3 and ContactHistory go as doubles).
template <class T> struct Flat { using type = T; static constexpr int width = 1; };
template <> struct Flat<Vec3> { using type = double; static constexpr int width = 3; };
template <> struct Flat<ForceTorque> { using type = double; static constexpr int width = sizeof(ForceTorque) / sizeof(double); };

template <class T>
std::vector<T> gather_rows(const std::vector<T>& mine, MPI_Comm comm) {
  using S = typename Flat<T>::type;
  const int w = Flat<T>::width;
  int rank = 0, size = 1;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &size);
  const int n = static_cast<int>(mine.size()) * w;
  std::vector<int> counts(size), offsets(size, 0);
  MPI_Gather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, comm);
  std::vector<T> all;
  if (rank == 0) {
    std::partial_sum(counts.begin(), counts.end() - 1, offsets.begin() + 1);
    all.resize((offsets.back() + counts.back()) / w);
  }
  MPI_Gatherv(reinterpret_cast<const S*>(mine.data()), n, mpi_type<S>(), reinterpret_cast<S*>(all.data()),
              counts.data(), offsets.data(), mpi_type<S>(), 0, comm);
  return all;
}

// Rank 0's `all`, rows [offset[r], offset[r] + count[r]) to rank r (count in rows).
template <class T>
std::vector<T> scatter_rows(const std::vector<T>& all, const std::vector<int>& rows, MPI_Comm comm) {
  using S = typename Flat<T>::type;
  const int w = Flat<T>::width;
  int rank = 0, size = 1;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &size);
  std::vector<int> counts(size, 0), offsets(size, 0);
  if (rank == 0) {
    for (int r = 0; r < size; ++r) counts[r] = rows[r] * w;
    std::partial_sum(counts.begin(), counts.end() - 1, offsets.begin() + 1);
  }
  int n = 0;
  MPI_Scatter(counts.data(), 1, MPI_INT, &n, 1, MPI_INT, 0, comm);
  std::vector<T> mine(n / w);
  MPI_Scatterv(reinterpret_cast<const S*>(all.data()), counts.data(), offsets.data(), mpi_type<S>(),
               reinterpret_cast<S*>(mine.data()), n, mpi_type<S>(), 0, comm);
  return mine;
}

template <class T>
void broadcast_rows(std::vector<T>& v, MPI_Comm comm) {
  using S = typename Flat<T>::type;
  unsigned long long n = v.size();
  MPI_Bcast(&n, 1, MPI_UNSIGNED_LONG_LONG, 0, comm);
  v.resize(n);
  MPI_Bcast(reinterpret_cast<S*>(v.data()), static_cast<int>(n * Flat<T>::width), mpi_type<S>(), 0, comm);
}


// ---------------------------------------------------------------------------------------------
// The file's content as plain arrays: what is written and what is read back.

struct HistoryRows {
  std::vector<std::int64_t> owner, partner;
  std::vector<Vec3> tangential, rolling;
  std::vector<double> torsion, max_overlap;
};

HistoryRows history_rows(const Particles& p) {
  HistoryRows h;
  for (std::size_t i = 0; i < p.n_owned; ++i)
    for (std::uint32_t k = p.history_first[i]; k < p.history_first[i + 1]; ++k) {
      const StoredHistory& s = p.history_store[k];
      h.owner.push_back(p.id[i]);
      h.partner.push_back(s.partner);
      h.tangential.push_back(s.history.tangential_spring);
      h.rolling.push_back(s.history.rolling_spring);
      h.torsion.push_back(s.history.torsion_spring);
      h.max_overlap.push_back(s.history.max_overlap);
    }
  return h;
}

std::vector<std::uint32_t> history_counts(const Particles& p) {
  std::vector<std::uint32_t> c(p.n_owned);
  for (std::size_t i = 0; i < p.n_owned; ++i) c[i] = p.history_first[i + 1] - p.history_first[i];
  return c;
}

// ---------------------------------------------------------------------------------------------
// HDF5 writing and reading (serial, by rank 0).

template <class T> hid_t file_type();
template <> hid_t file_type<double>() { return H5T_IEEE_F64LE; }
template <> hid_t file_type<std::int64_t>() { return H5T_STD_I64LE; }
template <> hid_t file_type<int>() { return H5T_STD_I32LE; }
template <> hid_t file_type<std::uint32_t>() { return H5T_STD_U32LE; }
template <class T> hid_t mem_type();
template <> hid_t mem_type<double>() { return H5T_NATIVE_DOUBLE; }
template <> hid_t mem_type<std::int64_t>() { return H5T_NATIVE_INT64; }
template <> hid_t mem_type<int>() { return H5T_NATIVE_INT; }
template <> hid_t mem_type<std::uint32_t>() { return H5T_NATIVE_UINT32; }

class Writer {
 public:
  explicit Writer(const std::string& path) : path_(path) {
    // File format of HDF5 1.8 or later: superblock and object headers carry checksums, so a
    // corrupted file fails a checksum instead of reaching HDF5's parsers with bad sizes
    // (fuzzing the reader found crashes inside libhdf5 1.10 on corrupted version-0 headers).
    Handle fapl = own(H5Pcreate(H5P_FILE_ACCESS), H5Pclose, "create a file access list");
    if (H5Pset_libver_bounds(fapl, H5F_LIBVER_V18, H5F_LIBVER_LATEST) < 0) fail("select the HDF5 1.8 file format");
    file_ = own(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl), H5Fclose, "create the file");
  }
  hid_t file() const { return file_; }

  Handle group(hid_t parent, const char* name) {
    return own(H5Gcreate2(parent, name, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose,
               std::string("create group ") + name);
  }
  template <class T>
  void dataset(hid_t parent, const std::string& name, const std::vector<T>& v) {
    using S = typename Flat<T>::type;
    const hsize_t dims[2] = {v.size(), 3};
    const int rank = Flat<T>::width == 1 ? 1 : 2;
    Handle space = own(H5Screate_simple(rank, dims, nullptr), H5Sclose, "create space of " + name);
    // Small chunks would cost more than compression saves on doubles; contiguous and plain.
    Handle d = own(H5Dcreate2(parent, name.c_str(), file_type<S>(), space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                   H5Dclose, "create " + name);
    if (!v.empty()) check(H5Dwrite(d, mem_type<S>(), H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()), "write " + name);
  }
  template <class T>
  void attribute(hid_t obj, const std::string& name, const T& value) {
    Handle space = own(H5Screate(H5S_SCALAR), H5Sclose, "create space of " + name);
    Handle a = own(H5Acreate2(obj, name.c_str(), file_type<T>(), space, H5P_DEFAULT, H5P_DEFAULT), H5Aclose,
                   "create attribute " + name);
    check(H5Awrite(a, mem_type<T>(), &value), "write attribute " + name);
  }
  void string_attribute(hid_t obj, const std::string& name, const std::string& value) {
    Handle type = own(H5Tcopy(H5T_C_S1), H5Tclose, "copy string type");
    check(H5Tset_size(type, value.size() + 1), "size string type");
    Handle space = own(H5Screate(H5S_SCALAR), H5Sclose, "create space of " + name);
    Handle a = own(H5Acreate2(obj, name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT), H5Aclose,
                   "create attribute " + name);
    check(H5Awrite(a, type, value.c_str()), "write attribute " + name);
  }
  void close() {
    check(H5Fflush(file_, H5F_SCOPE_GLOBAL), "flush");
    check(file_.reset(), "close");
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    const std::string detail = hdf5::hdf5_error_detail();
    throw std::runtime_error("checkpoint '" + path_ + "': cannot " + what + (detail.empty() ? "" : " (" + detail + ")"));
  }
  void check(herr_t s, const std::string& what) const {
    if (s < 0) fail(what);
  }
  Handle own(hid_t id, Handle::Closer c, const std::string& what) const {
    if (id < 0) fail(what);
    return Handle(id, c);
  }
  std::string path_;
  Handle file_;
};

class Reader {
 public:
  explicit Reader(const std::string& path) : path_(path) {
    if (!std::filesystem::exists(path)) throw CheckpointError("checkpoint '" + path + "' does not exist");
    if (H5Fis_hdf5(path.c_str()) <= 0) {
      H5Eclear2(H5E_DEFAULT);
      throw CheckpointError("checkpoint '" + path + "' is not an HDF5 file (or is truncated)");
    }
    file_ = own(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose, "open it (truncated?)");
  }
  hid_t file() const { return file_; }
  const std::string& path() const { return path_; }

  [[noreturn]] void fail(const std::string& what) const {
    const std::string detail = hdf5::hdf5_error_detail();
    throw CheckpointError("checkpoint '" + path_ + "': " + what + (detail.empty() ? "" : " (HDF5: " + detail + ")"));
  }
  Handle own(hid_t id, Handle::Closer c, const std::string& what) const {
    if (id < 0) fail("cannot " + what);
    return Handle(id, c);
  }
  bool has(hid_t loc, const std::string& name) const {
    const htri_t e = H5Lexists(loc, name.c_str(), H5P_DEFAULT);
    if (e < 0) fail("cannot look up '" + name + "'");
    return e > 0;
  }
  Handle group(hid_t loc, const std::string& name) const {
    if (!has(loc, name)) fail("missing group '" + name + "'");
    return own(H5Gopen2(loc, name.c_str(), H5P_DEFAULT), H5Gclose, "open group '" + name + "'");
  }
  // A dataset of exactly `rows` rows (any count if rows < 0) and the width of T.
  template <class T>
  std::vector<T> dataset(hid_t loc, const std::string& name, long rows) const {
    using S = typename Flat<T>::type;
    if (!has(loc, name)) fail("missing dataset '" + name + "'");
    Handle d = own(H5Dopen2(loc, name.c_str(), H5P_DEFAULT), H5Dclose, "open dataset '" + name + "'");
    Handle space = own(H5Dget_space(d), H5Sclose, "get the space of '" + name + "'");
    const int nd = H5Sget_simple_extent_ndims(space);
    hsize_t dims[2] = {0, 0};
    const int want = Flat<T>::width == 1 ? 1 : 2;
    if (nd != want || H5Sget_simple_extent_dims(space, dims, nullptr) != nd || (want == 2 && dims[1] != 3))
      fail("dataset '" + name + "' has the wrong shape");
    if (rows >= 0 && dims[0] != static_cast<hsize_t>(rows))
      fail("dataset '" + name + "' has " + std::to_string(dims[0]) + " rows, expected " + std::to_string(rows));
    if (dims[0] > (1ULL << 34)) fail("dataset '" + name + "' is implausibly large");
    Handle type = own(H5Dget_type(d), H5Tclose, "get the type of '" + name + "'");
    if (H5Tget_class(type) != H5Tget_class(file_type<S>())) fail("dataset '" + name + "' has the wrong type");
    std::vector<T> v(dims[0]);
    if (!v.empty() && H5Dread(d, mem_type<S>(), H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()) < 0)
      fail("cannot read dataset '" + name + "' (truncated file?)");
    return v;
  }
  template <class T>
  T attribute(hid_t obj, const std::string& name) const {
    const htri_t e = H5Aexists(obj, name.c_str());
    if (e <= 0) fail("missing attribute '" + name + "'");
    Handle a = own(H5Aopen(obj, name.c_str(), H5P_DEFAULT), H5Aclose, "open attribute '" + name + "'");
    Handle space = own(H5Aget_space(a), H5Sclose, "get the space of attribute '" + name + "'");
    if (H5Sget_simple_extent_npoints(space) != 1) fail("attribute '" + name + "' is not a scalar");
    Handle type = own(H5Aget_type(a), H5Tclose, "get the type of attribute '" + name + "'");
    if (H5Tget_class(type) != H5Tget_class(file_type<T>())) fail("attribute '" + name + "' has the wrong type");
    T v{};
    if (H5Aread(a, mem_type<T>(), &v) < 0) fail("cannot read attribute '" + name + "'");
    return v;
  }
  std::string string_attribute(hid_t obj, const std::string& name) const {
    const htri_t e = H5Aexists(obj, name.c_str());
    if (e <= 0) fail("missing attribute '" + name + "'");
    Handle a = own(H5Aopen(obj, name.c_str(), H5P_DEFAULT), H5Aclose, "open attribute '" + name + "'");
    Handle type = own(H5Aget_type(a), H5Tclose, "get the type of attribute '" + name + "'");
    if (H5Tget_class(type) != H5T_STRING || H5Tis_variable_str(type) != 0)
      fail("attribute '" + name + "' is not a fixed-length string");
    Handle space = own(H5Aget_space(a), H5Sclose, "get the space of attribute '" + name + "'");
    if (H5Sget_simple_extent_npoints(space) != 1) fail("attribute '" + name + "' is not a scalar");
    const std::size_t n = H5Tget_size(type);
    if (n == 0 || n > (1u << 26)) fail("attribute '" + name + "' has an implausible length");
    std::string s(n, '\0');
    if (H5Aread(a, type, s.data()) < 0) fail("cannot read attribute '" + name + "'");
    s.resize(std::strlen(s.c_str()));
    return s;
  }

 private:
  std::string path_;
  Handle file_;
};

// Attributes of a group by name: numbers (double), strings.
struct AttributeList {
  std::vector<std::string> numbers, strings;
};

AttributeList attribute_names(const Reader& r, hid_t obj) {
  AttributeList out;
  H5O_info_t info;
  if (H5Oget_info2(obj, &info, H5O_INFO_NUM_ATTRS) < 0) r.fail("cannot list attributes");
  for (hsize_t i = 0; i < info.num_attrs; ++i) {
    char name[256];
    const ssize_t n = H5Aget_name_by_idx(obj, ".", H5_INDEX_NAME, H5_ITER_INC, i, name, sizeof name, H5P_DEFAULT);
    if (n < 0 || n >= static_cast<ssize_t>(sizeof name)) r.fail("bad attribute name");
    Handle a = r.own(H5Aopen(obj, name, H5P_DEFAULT), H5Aclose, std::string("open attribute ") + name);
    Handle t = r.own(H5Aget_type(a), H5Tclose, "get attribute type");
    (H5Tget_class(t) == H5T_STRING ? out.strings : out.numbers).push_back(name);
  }
  return out;
}

std::vector<std::string> dataset_names(const Reader& r, hid_t grp) {
  std::vector<std::string> names;
  H5G_info_t info;
  if (H5Gget_info(grp, &info) < 0) r.fail("cannot list /state");
  for (hsize_t i = 0; i < info.nlinks; ++i) {
    char name[256];
    const ssize_t n = H5Lget_name_by_idx(grp, ".", H5_INDEX_NAME, H5_ITER_INC, i, name, sizeof name, H5P_DEFAULT);
    if (n < 0 || n >= static_cast<ssize_t>(sizeof name)) r.fail("bad dataset name in /state");
    names.push_back(name);
  }
  return names;
}

void write_cell(Writer& w, hid_t parent, const char* name, const PeriodicCell::State& c) {
  Handle g = w.group(parent, name);
  const std::vector<double> length{c.length.x, c.length.y, c.length.z};
  w.dataset(g, "length", length);
  w.attribute(g, "periodic_x", int(c.periodic[0]));
  w.attribute(g, "periodic_y", int(c.periodic[1]));
  w.attribute(g, "periodic_z", int(c.periodic[2]));
  w.attribute(g, "lees_edwards", int(c.lees_edwards));
  w.attribute(g, "shear_rate", c.shear_rate);
  w.attribute(g, "offset_at_build", c.offset_at_build);
  w.attribute(g, "drift", c.drift);
  w.attribute(g, "wedge_opening", c.wedge_opening);
}

PeriodicCell::State read_cell(const Reader& r, hid_t parent, const char* name, int version) {
  Handle g = r.group(parent, name);
  PeriodicCell::State c;
  const auto L = r.dataset<double>(g, "length", 3);
  c.length = {L[0], L[1], L[2]};
  for (int d = 0; d < 3; ++d) {
    c.periodic[d] = r.attribute<int>(g, std::string("periodic_") + "xyz"[d]) != 0;
    if (!(c.length[d] > 0) || !std::isfinite(c.length[d])) r.fail(std::string("cell ") + name + " has a bad box length");
  }
  c.lees_edwards = r.attribute<int>(g, "lees_edwards") != 0;
  c.shear_rate = r.attribute<double>(g, "shear_rate");
  c.offset_at_build = r.attribute<double>(g, "offset_at_build");
  c.drift = r.attribute<double>(g, "drift");
  // Version 1: "length_drift" (a sum that nothing read) is ignored; without "wedge_opening"
  // (files from before the split-bottom scene was checkpointed) the cell is a cuboid.
  if (version >= 2 || H5Aexists(g, "wedge_opening") > 0) c.wedge_opening = r.attribute<double>(g, "wedge_opening");
  if (!(c.wedge_opening >= 0 && c.wedge_opening <= 0.5 * std::numbers::pi + 1e-12))
    r.fail(std::string("cell ") + name + " has a bad wedge opening");
  if (c.wedge_opening > 0 && (c.periodic[0] || c.periodic[1] || c.periodic[2] || c.lees_edwards))
    r.fail(std::string("cell ") + name + " is a wedge with periodic faces");
  return c;
}

// Test hook for the kill -9 test: RHEODEM_TEST_KILL_DURING_CHECKPOINT=N kills the process
// half-way through writing its N-th checkpoint (the temporary file).
void maybe_die_mid_write() {
  static int writes = 0;
  ++writes;
  if (const char* e = std::getenv("RHEODEM_TEST_KILL_DURING_CHECKPOINT"); e && std::atoi(e) == writes) std::raise(SIGKILL);
}

// The whole global state (rank 0 only) into `path`.
void write_file(const std::string& path, const CheckpointData& d, const Particles& p, const std::vector<Vec3>& x_now,
                const std::vector<std::uint32_t>& hcount, const HistoryRows& h, const std::vector<std::int64_t>& rank_counts) {
  Writer w(path);
  const hid_t f = w.file();
  w.string_attribute(f, "format", kFormat);
  w.attribute(f, "format_version", kCheckpointFormatVersion);
  w.string_attribute(f, "rheodem_version", RHEODEM_VERSION);
  w.attribute(f, "step", static_cast<std::int64_t>(d.step));
  w.attribute(f, "time", d.time);
  w.attribute(f, "ranks", d.ranks);
  w.attribute(f, "threads", d.threads);
  w.attribute(f, "particles", static_cast<std::int64_t>(p.id.size()));
  w.attribute(f, "histories", static_cast<std::int64_t>(h.owner.size()));
  w.string_attribute(f, "config", d.config_toml);
  {
    Handle g = w.group(f, "particles");
    w.dataset(g, "rank_counts", rank_counts);
    w.dataset(g, "id", p.id);
    w.dataset(g, "species", p.species);
    w.dataset(g, "radius", p.radius);
    w.dataset(g, "mass", p.mass);
    w.dataset(g, "inv_mass", p.inv_mass);
    w.dataset(g, "inv_inertia", p.inv_inertia);
    w.dataset(g, "x_at_build", p.x);
    w.dataset(g, "position", x_now);
    w.dataset(g, "velocity", p.v);
    w.dataset(g, "angular_velocity", p.w);
    w.dataset(g, "force", forces(p));
    w.dataset(g, "torque", torques(p));
    w.dataset(g, "history_count", hcount);
  }
  maybe_die_mid_write();
  {
    Handle g = w.group(f, "histories");
    w.dataset(g, "owner", h.owner);
    w.dataset(g, "partner", h.partner);
    w.dataset(g, "tangential", h.tangential);
    w.dataset(g, "rolling", h.rolling);
    w.dataset(g, "torsion", h.torsion);
    w.dataset(g, "max_overlap", h.max_overlap);
  }
  {
    Handle g = w.group(f, "cell");
    write_cell(w, g, "now", d.cell_now);
    write_cell(w, g, "at_build", d.cell_at_build);
  }
  {
    Handle g = w.group(f, "simulation");
    w.attribute(g, "last_contacts", static_cast<std::int64_t>(d.last_contacts));
    w.dataset(g, "last_virial", std::vector<double>(&d.last_virial.m[0][0], &d.last_virial.m[0][0] + 9));
  }
  {
    Handle g = w.group(f, "state");
    for (const auto& [k, v] : d.extras.numbers) w.attribute(g, k, v);
    for (const auto& [k, v] : d.extras.strings) w.string_attribute(g, k, v);
    for (const auto& [k, v] : d.extras.arrays) w.dataset(g, k, v);
  }
  w.close();
}

void fsync_path(const std::string& path, bool directory) {
  const int fd = ::open(path.c_str(), directory ? O_RDONLY | O_DIRECTORY : O_RDONLY);
  if (fd < 0) return;  // best effort: a missing fsync only weakens the crash guarantee
  ::fsync(fd);
  ::close(fd);
}

// Checks the ids are unique and the histories name existing particles; the owner holds the
// contact with the partner of higher id. A negative partner -1 - k is wall k of the scene's
// force contributions (ForceContribution::stash_histories), at most kMaxWalls of them.
void validate(const Reader& r, const Particles& p, const HistoryRows& h) {
  constexpr std::int64_t kMaxWalls = 64;
  std::vector<std::int64_t> ids = p.id;
  std::sort(ids.begin(), ids.end());
  if (std::adjacent_find(ids.begin(), ids.end()) != ids.end()) r.fail("particle ids are not unique");
  for (std::size_t k = 0; k < h.owner.size(); ++k) {
    if (h.partner[k] < 0 && h.partner[k] >= -kMaxWalls) continue;  // a wall contact
    if (!std::binary_search(ids.begin(), ids.end(), h.partner[k]) || h.partner[k] <= h.owner[k])
      r.fail("contact history " + std::to_string(k) + " names a bad partner id " + std::to_string(h.partner[k]));
  }
  for (std::size_t i = 0; i < p.id.size(); ++i) {
    if (!(p.radius[i] > 0) || !(p.mass[i] > 0)) r.fail("particle " + std::to_string(p.id[i]) + " has a bad radius or mass");
    for (const Vec3* a : {&p.x[i], &p.v[i], &p.w[i], &p.ft[i].f, &p.ft[i].t})
      if (!std::isfinite(a->x) || !std::isfinite(a->y) || !std::isfinite(a->z))
        r.fail("particle " + std::to_string(p.id[i]) + " has a non-finite value");
  }
}

struct FileContent {
  CheckpointData d;  // d.particles: all particles, in file order, with histories stashed
  std::vector<std::int64_t> rank_counts;
};

// Version 1 stored the cell of each written coarse-graining window with one more value, a length
// drift that nothing read, before the wedge opening: 9 state values, then 12 cell values.
void convert_version_1_extras(CheckpointExtras& x) {
  constexpr std::size_t kState = 9, kDriftAt = kState + 10, kOldSize = kState + 12;
  for (auto& [key, v] : x.arrays)
    if (key.starts_with("cg.") && key.find(".window.") != std::string::npos && key.ends_with(".meta") &&
        v.size() == kOldSize)
      v.erase(v.begin() + kDriftAt);
}

FileContent read_file(const std::string& path) {
  hdf5::QuietHdf5Errors quiet;
  Reader r(path);
  const hid_t f = r.file();
  if (!H5Aexists(f, "format") || r.string_attribute(f, "format") != kFormat) {
    H5Eclear2(H5E_DEFAULT);
    throw CheckpointError("'" + path + "' is an HDF5 file but not a rheodem checkpoint (no format = \"" +
                          std::string(kFormat) + "\" attribute)");
  }
  const int version = r.attribute<int>(f, "format_version");
  if (version != kCheckpointFormatVersion && version != kOldestConvertedCheckpointVersion)
    r.fail("format version " + std::to_string(version) + ", this rheodem (" RHEODEM_VERSION ") reads version " +
           std::to_string(kCheckpointFormatVersion) + " (and converts version " +
           std::to_string(kOldestConvertedCheckpointVersion) + " as it reads it)");
  FileContent c;
  CheckpointData& d = c.d;
  d.step = static_cast<long>(r.attribute<std::int64_t>(f, "step"));
  d.time = r.attribute<double>(f, "time");
  d.ranks = r.attribute<int>(f, "ranks");
  d.threads = r.attribute<int>(f, "threads");
  d.config_toml = r.string_attribute(f, "config");
  const auto n = r.attribute<std::int64_t>(f, "particles");
  const auto nh = r.attribute<std::int64_t>(f, "histories");
  if (n < 0 || nh < 0 || d.ranks < 1 || d.step < 0) r.fail("bad particle, history, rank or step count");
  Particles& p = d.particles;
  {
    Handle g = r.group(f, "particles");
    c.rank_counts = r.dataset<std::int64_t>(g, "rank_counts", d.ranks);
    std::int64_t total = 0;
    for (auto k : c.rank_counts) {
      if (k < 0) r.fail("negative rank count");
      total += k;
    }
    if (total != n) r.fail("rank counts add up to " + std::to_string(total) + ", not " + std::to_string(n));
    p.id = r.dataset<std::int64_t>(g, "id", n);
    p.species = r.dataset<int>(g, "species", n);
    p.radius = r.dataset<double>(g, "radius", n);
    p.mass = r.dataset<double>(g, "mass", n);
    p.inv_mass = r.dataset<double>(g, "inv_mass", n);
    p.inv_inertia = r.dataset<double>(g, "inv_inertia", n);
    p.x = r.dataset<Vec3>(g, "x_at_build", n);
    d.position_now = r.dataset<Vec3>(g, "position", n);
    p.v = r.dataset<Vec3>(g, "velocity", n);
    p.w = r.dataset<Vec3>(g, "angular_velocity", n);
    set_forces_and_torques(p, r.dataset<Vec3>(g, "force", n), r.dataset<Vec3>(g, "torque", n));
    p.n_owned = static_cast<std::size_t>(n);
    const auto count = r.dataset<std::uint32_t>(g, "history_count", n);
    p.history_first.assign(n + 1, 0);
    for (std::int64_t i = 0; i < n; ++i) {
      p.history_first[i + 1] = p.history_first[i] + count[i];
      if (p.history_first[i + 1] < p.history_first[i]) r.fail("history counts overflow");
    }
    if (p.history_first.back() != static_cast<std::uint64_t>(nh)) r.fail("history counts do not add up to 'histories'");
  }
  HistoryRows h;
  {
    Handle g = r.group(f, "histories");
    h.owner = r.dataset<std::int64_t>(g, "owner", nh);
    h.partner = r.dataset<std::int64_t>(g, "partner", nh);
    h.tangential = r.dataset<Vec3>(g, "tangential", nh);
    h.rolling = r.dataset<Vec3>(g, "rolling", nh);
    h.torsion = r.dataset<double>(g, "torsion", nh);
    h.max_overlap = r.dataset<double>(g, "max_overlap", nh);
  }
  for (std::int64_t i = 0; i < n; ++i)
    for (std::uint32_t k = p.history_first[i]; k < p.history_first[i + 1]; ++k)
      if (h.owner[k] != p.id[i]) r.fail("contact history " + std::to_string(k) + " is not stored with its owner");
  validate(r, p, h);
  p.history_store.resize(nh);
  for (std::int64_t k = 0; k < nh; ++k)
    p.history_store[k] = {h.partner[k], {h.tangential[k], h.rolling[k], h.torsion[k], h.max_overlap[k]}};
  {
    Handle g = r.group(f, "cell");
    d.cell_now = read_cell(r, g, "now", version);
    d.cell_at_build = read_cell(r, g, "at_build", version);
  }
  {
    Handle g = r.group(f, "simulation");
    d.last_contacts = static_cast<long>(r.attribute<std::int64_t>(g, "last_contacts"));
    const auto v = r.dataset<double>(g, "last_virial", 9);
    std::copy(v.begin(), v.end(), &d.last_virial.m[0][0]);
  }
  {
    Handle g = r.group(f, "state");
    const AttributeList a = attribute_names(r, g);
    for (const auto& k : a.numbers) d.extras.numbers[k] = r.attribute<double>(g, k);
    for (const auto& k : a.strings) d.extras.strings[k] = r.string_attribute(g, k);
    for (const auto& k : dataset_names(r, g)) d.extras.arrays[k] = r.dataset<double>(g, k, -1);
  }
  if (version == 1) convert_version_1_extras(d.extras);
  return c;
}

// Sends every field of one rank's share (rank 0 -> all ranks, by rows per rank or whole).
void distribute(Particles& p, std::vector<Vec3>& x_now, const std::vector<int>* rows, MPI_Comm comm) {
  auto move = [&](auto& v) {
    if (rows) v = scatter_rows(v, *rows, comm); else broadcast_rows(v, comm);
  };
  move(p.id); move(p.species); move(p.radius); move(p.mass); move(p.inv_mass); move(p.inv_inertia);
  move(p.x); move(x_now); move(p.v); move(p.w); move(p.ft);
  p.n_owned = p.id.size();
}

}  // namespace

// ---------------------------------------------------------------------------------------------

double CheckpointExtras::number(const std::string& key) const {
  auto it = numbers.find(key);
  if (it == numbers.end()) throw CheckpointError("checkpoint lacks state value '" + key + "'");
  return it->second;
}
double CheckpointExtras::number_or(const std::string& key, double fallback) const {
  auto it = numbers.find(key);
  return it == numbers.end() ? fallback : it->second;
}
const std::string& CheckpointExtras::string(const std::string& key) const {
  auto it = strings.find(key);
  if (it == strings.end()) throw CheckpointError("checkpoint lacks state string '" + key + "'");
  return it->second;
}
const std::vector<double>& CheckpointExtras::array(const std::string& key) const {
  auto it = arrays.find(key);
  if (it == arrays.end()) throw CheckpointError("checkpoint lacks state array '" + key + "'");
  return it->second;
}

CheckpointData capture_checkpoint(const Simulation& sim) {
  CheckpointData d;
  capture_checkpoint(sim, d);
  return d;
}

void capture_checkpoint(const Simulation& sim, CheckpointData& d) {
  const Particles& src = sim.particles();
  Particles& p = d.particles;
  const std::size_t n = src.n_owned;
  auto owned = [n](auto& into, const auto& v) { into.assign(v.begin(), v.begin() + n); };
  owned(p.species, src.species); owned(p.radius, src.radius);
  owned(p.mass, src.mass); owned(p.inv_mass, src.inv_mass); owned(p.inv_inertia, src.inv_inertia);
  owned(p.v, src.v); owned(p.w, src.w); owned(p.ft, src.ft);
  const std::vector<Vec3>& at_build = sim.neighbors().positions_at_build();
  p.x.assign(at_build.begin(), at_build.end());
  owned(d.position_now, src.x);
  // The pair list's partners are local indices into the live set, ghosts included: stash
  // against all the live ids (stash_histories reads only ids and n_owned), then keep the owned.
  p.id.assign(src.id.begin(), src.id.end());
  p.n_owned = n;
  sim.neighbors().stash_histories(p);
  sim.stash_contribution_histories(p);  // wall contacts, under negative partner ids
  p.id.resize(n);
  d.cell_now = sim.cell().state();
  d.cell_at_build = sim.cell_at_build().state();
  d.time = sim.time();
  d.step = sim.step_count();
  d.last_virial = sim.last_contact_virial();
  d.last_contacts = sim.last_contact_count();
  d.ranks = sim.domain().size();
  d.threads = omp_threads();
}

namespace {

void write_checkpoint_blocks(const std::string& path, const CheckpointData& d, MPI_Comm comm,
                             const std::vector<std::int64_t>* block_counts);

// The members' parts joined in member order: their rows one block after the other.
CheckpointData join_members(const std::vector<const CheckpointData*>& parts, std::vector<std::int64_t>& counts) {
  CheckpointData all = *parts[0];
  Particles& p = all.particles;
  counts = {static_cast<std::int64_t>(p.id.size())};
  for (std::size_t m = 1; m < parts.size(); ++m) {
    const Particles& q = parts[m]->particles;
    auto append = [](auto& into, const auto& from) { into.insert(into.end(), from.begin(), from.end()); };
    append(p.id, q.id); append(p.species, q.species); append(p.radius, q.radius); append(p.mass, q.mass);
    append(p.inv_mass, q.inv_mass); append(p.inv_inertia, q.inv_inertia); append(p.x, q.x); append(p.v, q.v);
    append(p.w, q.w); append(p.ft, q.ft); append(all.position_now, parts[m]->position_now);
    const std::uint32_t base = p.history_first.back();
    for (std::size_t i = 1; i < q.history_first.size(); ++i) p.history_first.push_back(base + q.history_first[i]);
    append(p.history_store, q.history_store);
    counts.push_back(static_cast<std::int64_t>(q.id.size()));
  }
  p.n_owned = p.id.size();
  all.ranks = static_cast<int>(parts.size());
  return all;
}

}  // namespace

void write_checkpoint(const std::string& path, const CheckpointData& d, const Domain& dom, MPI_Comm comm) {
  ThreadTeam* team = dom.team();
  if (!team) return write_checkpoint(path, d, comm);
  std::string error;
  team->at_first(dom.rank(), &d, [&](const std::vector<const CheckpointData*>& parts) {
    std::vector<std::int64_t> counts;
    try {
      write_checkpoint_blocks(path, join_members(parts, counts), comm, &counts);
    } catch (const std::exception& e) {
      error = e.what();
    }
  });
  dom.broadcast(error, 0);
  if (!error.empty()) throw std::runtime_error(error);
}

CheckpointData member_part(const CheckpointData& d, int member, int members) {
  CheckpointData part = d;
  if (d.ranks != members || d.block_counts.size() != static_cast<std::size_t>(members)) return part;
  std::int64_t first = 0;
  for (int m = 0; m < member; ++m) first += d.block_counts[m];
  std::vector<std::uint32_t> rows(static_cast<std::size_t>(d.block_counts[member]));
  std::iota(rows.begin(), rows.end(), static_cast<std::uint32_t>(first));
  part.particles.permute(rows);
  part.position_now.assign(d.position_now.begin() + first, d.position_now.begin() + first + d.block_counts[member]);
  return part;
}

void write_checkpoint(const std::string& path, const CheckpointData& d, MPI_Comm comm) {
  write_checkpoint_blocks(path, d, comm, nullptr);
}

namespace {

// block_counts: the rows per block, where one rank writes the blocks of several (a thread
// team's members); null: one block per rank of comm.
void write_checkpoint_blocks(const std::string& path, const CheckpointData& d, MPI_Comm comm,
                             const std::vector<std::int64_t>* block_counts) {
  int rank = 0, size = 1;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &size);
  const Particles& mine = d.particles;
  Particles all;
  all.id = gather_rows(mine.id, comm); all.species = gather_rows(mine.species, comm);
  all.radius = gather_rows(mine.radius, comm); all.mass = gather_rows(mine.mass, comm);
  all.inv_mass = gather_rows(mine.inv_mass, comm); all.inv_inertia = gather_rows(mine.inv_inertia, comm);
  all.x = gather_rows(mine.x, comm); all.v = gather_rows(mine.v, comm); all.w = gather_rows(mine.w, comm);
  all.ft = gather_rows(mine.ft, comm);
  const std::vector<Vec3> x_now = gather_rows(d.position_now, comm);
  const std::vector<std::uint32_t> hcount = gather_rows(history_counts(mine), comm);
  const HistoryRows hm = history_rows(mine);
  HistoryRows h{gather_rows(hm.owner, comm), gather_rows(hm.partner, comm), gather_rows(hm.tangential, comm),
                gather_rows(hm.rolling, comm), gather_rows(hm.torsion, comm), gather_rows(hm.max_overlap, comm)};
  const std::vector<std::int64_t> counts =
      block_counts ? *block_counts : gather_rows(std::vector<std::int64_t>{static_cast<std::int64_t>(mine.id.size())}, comm);
  std::string error;
  if (rank == 0) {
    const std::string temp = path + ".tmp";
    try {
      hdf5::QuietHdf5Errors quiet;
      write_file(temp, d, all, x_now, hcount, h, counts);
      fsync_path(temp, false);
      if (std::rename(temp.c_str(), path.c_str()) != 0)
        throw std::runtime_error("checkpoint '" + path + "': cannot rename '" + temp + "' to it: " + std::strerror(errno));
      fsync_path(std::filesystem::absolute(path).parent_path().string(), true);
    } catch (const std::exception& e) {
      error = e.what();
      std::remove(temp.c_str());
    }
  }
  broadcast_string(error, 0, comm);
  if (!error.empty()) throw std::runtime_error(error);
}

}  // namespace

CheckpointData read_checkpoint_serial(const std::string& path) { return read_file(path).d; }

namespace {

// The [section] lines of a resolved config that must agree for a restart.
std::string physics_part(const std::string& toml) {
  std::istringstream in(toml);
  std::string line, section, out;
  while (std::getline(in, line)) {
    if (!line.empty() && line[0] == '[') section = line;
    if (section == "[output]" || section == "[checkpoint]" || section == "[run]") continue;
    out += line + "\n";
  }
  return out;
}

}  // namespace

void check_restart_config(const std::string& checkpoint_toml, const std::string& config_toml, const std::string& path) {
  const std::string a = physics_part(checkpoint_toml), b = physics_part(config_toml);
  if (a == b) return;
  std::istringstream ia(a), ib(b);
  std::string la, lb;
  while (std::getline(ia, la) && std::getline(ib, lb) && la == lb) {}
  throw CheckpointError("checkpoint '" + path + "' was written with another config: '" + la + "' there, '" + lb +
                        "' now (only [output], [checkpoint] and [run] may change on restart)");
}

CheckpointData read_checkpoint(const std::string& path, MPI_Comm comm) {
  int rank = 0, size = 1;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &size);
  FileContent c;
  std::string error;
  if (rank == 0) {
    try {
      c = read_file(path);
    } catch (const std::exception& e) {
      error = e.what();
    }
  }
  broadcast_string(error, 0, comm);
  if (!error.empty()) throw CheckpointError(error);
  CheckpointData& d = c.d;
  // Scalars and extras (rank 0's) everywhere.
  {
    std::vector<double> s{d.time, double(d.step), double(d.ranks), double(d.threads), double(d.last_contacts)};
    broadcast_rows(s, comm);
    d.time = s[0]; d.step = long(s[1]); d.ranks = int(s[2]); d.threads = int(s[3]); d.last_contacts = long(s[4]);
    MPI_Bcast(&d.last_virial.m[0][0], 9, MPI_DOUBLE, 0, comm);
    MPI_Bcast(&d.cell_now, sizeof d.cell_now, MPI_BYTE, 0, comm);
    MPI_Bcast(&d.cell_at_build, sizeof d.cell_at_build, MPI_BYTE, 0, comm);
    broadcast_string(d.config_toml, 0, comm);
    std::string packed;
    for (const auto& [k, v] : d.extras.strings) packed += k + '\0' + v + '\0';
    broadcast_string(packed, 0, comm);
    d.extras.strings.clear();
    for (std::size_t pos = 0; pos < packed.size();) {
      const std::size_t a = packed.find('\0', pos), b = packed.find('\0', a + 1);
      d.extras.strings[packed.substr(pos, a - pos)] = packed.substr(a + 1, b - a - 1);
      pos = b + 1;
    }
    std::vector<std::string> keys;
    std::string names;
    for (const auto& [k, v] : d.extras.numbers) names += k + '\0';
    for (const auto& [k, v] : d.extras.arrays) names += k + '\0';
    int n_numbers = static_cast<int>(d.extras.numbers.size());
    MPI_Bcast(&n_numbers, 1, MPI_INT, 0, comm);
    broadcast_string(names, 0, comm);
    for (std::size_t pos = 0; pos < names.size();) {
      const std::size_t a = names.find('\0', pos);
      keys.push_back(names.substr(pos, a - pos));
      pos = a + 1;
    }
    for (int k = 0; k < static_cast<int>(keys.size()); ++k) {
      if (k < n_numbers) {
        MPI_Bcast(&d.extras.numbers[keys[k]], 1, MPI_DOUBLE, 0, comm);
      } else {
        broadcast_rows(d.extras.arrays[keys[k]], comm);
      }
    }
  }
  // Particles: each rank its own block when the rank count matches, else all of them.
  Particles& p = d.particles;
  const bool same_ranks = d.ranks == size;
  if (!same_ranks) {
    d.block_counts = c.rank_counts;
    broadcast_rows(d.block_counts, comm);
  }
  std::vector<int> rows(size, 0);
  if (rank == 0 && same_ranks)
    for (int r = 0; r < size; ++r) rows[r] = static_cast<int>(c.rank_counts[r]);
  std::vector<std::uint32_t> hcount;
  HistoryRows h;
  if (rank == 0) {
    hcount = history_counts(p);
    h = history_rows(p);
  }
  std::vector<int> hrows(size, 0);
  if (rank == 0 && same_ranks) {
    std::size_t a = 0;
    for (int r = 0; r < size; ++r) {
      const std::size_t b = a + rows[r];
      hrows[r] = static_cast<int>(p.history_first[b] - p.history_first[a]);
      a = b;
    }
  }
  distribute(p, d.position_now, same_ranks ? &rows : nullptr, comm);
  auto move = [&](auto& v, const std::vector<int>& r) {
    if (same_ranks) v = scatter_rows(v, r, comm); else broadcast_rows(v, comm);
  };
  move(hcount, rows);
  move(h.owner, hrows); move(h.partner, hrows); move(h.tangential, hrows); move(h.rolling, hrows);
  move(h.torsion, hrows); move(h.max_overlap, hrows);
  p.history_first.assign(p.n_owned + 1, 0);
  for (std::size_t i = 0; i < p.n_owned; ++i) p.history_first[i + 1] = p.history_first[i] + hcount[i];
  p.history_store.resize(h.owner.size());
  for (std::size_t k = 0; k < h.owner.size(); ++k)
    p.history_store[k] = {h.partner[k], {h.tangential[k], h.rolling[k], h.torsion[k], h.max_overlap[k]}};
  return d;
}

Simulation resume_simulation(CheckpointData& d, const ContactParams& contact, double dt, double skin, Domain domain,
                             const std::function<void(Simulation&)>& before_rebuild) {
  Simulation::ResumeState now;
  now.time = d.time;
  now.step = d.step;
  now.cell = PeriodicCell::from_state(d.cell_now);
  now.id = d.particles.id;
  now.position = d.position_now;
  now.last_virial = d.last_virial;
  now.last_contacts = d.last_contacts;
  // read_checkpoint hands each rank its own particles when the rank count is the writer's.
  const bool own_part = domain.parallel() && d.ranks == domain.size();
  Simulation sim(std::move(d.particles), PeriodicCell::from_state(d.cell_at_build), contact, dt, skin, domain,
                 own_part ? Simulation::Handed::own_part : Simulation::Handed::whole_scene);
  if (before_rebuild) before_rebuild(sim);
  sim.resume(now);
  return sim;
}

// ---------------------------------------------------------------------------------------------

CheckpointFiles::CheckpointFiles(const std::string& output_file, int keep) : keep_(keep) {
  namespace fs = std::filesystem;
  const fs::path out(output_file);
  dir_ = out.parent_path().empty() ? "." : out.parent_path().string();
  std::string stem = out.filename().string();
  if (stem.size() > 3 && stem.ends_with(".h5")) stem.resize(stem.size() - 3);
  prefix_ = stem + ".ckpt.";
}

std::string CheckpointFiles::path_for(long step) const {
  char digits[32];
  std::snprintf(digits, sizeof digits, "%012ld", step);
  return (std::filesystem::path(dir_) / (prefix_ + digits + ".h5")).string();
}

std::vector<std::string> CheckpointFiles::existing() const {
  namespace fs = std::filesystem;
  std::vector<std::string> found;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir_, ec)) {
    const std::string name = e.path().filename().string();
    if (name.size() == prefix_.size() + 15 && name.starts_with(prefix_) && name.ends_with(".h5") &&
        std::all_of(name.begin() + prefix_.size(), name.end() - 3, [](char c) { return c >= '0' && c <= '9'; }))
      found.push_back(e.path().string());
  }
  std::sort(found.rbegin(), found.rend());  // fixed-width step numbers: newest first
  return found;
}

void CheckpointFiles::write(const CheckpointData& d, MPI_Comm comm) const { write(d, Domain{}, comm); }

void CheckpointFiles::write(const CheckpointData& d, const Domain& dom, MPI_Comm comm) const {
  write_checkpoint(path_for(d.step), d, dom, comm);
  int rank = 0;
  MPI_Comm_rank(comm, &rank);
  if (rank != 0 || dom.rank() != 0) return;
  const auto all = existing();
  for (std::size_t k = static_cast<std::size_t>(keep_); k < all.size(); ++k) std::remove(all[k].c_str());
}

std::string newest_valid_checkpoint(const std::string& output_file, MPI_Comm comm) {
  int rank = 0;
  MPI_Comm_rank(comm, &rank);
  std::string found;
  if (rank == 0) {
    for (const auto& path : CheckpointFiles(output_file, 1).existing()) {
      try {
        read_file(path);
        found = path;
        break;
      } catch (const std::exception& e) {
        std::fprintf(stderr, "rheodem: skipping unusable checkpoint: %s\n", e.what());
      }
    }
  }
  broadcast_string(found, 0, comm);
  return found;
}

}  // namespace rheodem
