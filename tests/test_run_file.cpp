// RunFile: writes a file through the parallel HDF5 driver and reads it back with the plain
// (serial) C API, comparing values exactly. Meant to run with 1 and with 2 MPI ranks; with 2,
// the ranks hold different particles and the snapshot datasets must list them in rank order.
#include <gtest/gtest.h>
#include <hdf5.h>
#include <mpi.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <stdexcept>

#include "analysis/output/run_file.hpp"
#include "tests/test_exit_code.hpp"

namespace rheodem {
namespace {

int g_rank = 0, g_size = 1;
std::string g_dir;  // temporary directory shared by all ranks

std::string in_dir(const std::string& name) { return g_dir + "/" + name; }

// ---- test particles ---------------------------------------------------------------------------

// Rank r owns r + 2 particles in snapshot 0; in snapshot 1 the last rank owns none (when there
// are several ranks), so an empty rank has to take part in the collective writes.
std::size_t local_count(int r, int snap) {
  if (snap == 0) return static_cast<std::size_t>(r) + 2;
  return (g_size > 1 && r == g_size - 1) ? 0 : static_cast<std::size_t>(r) + 1;
}

std::int64_t particle_id(int r, std::size_t j) { return 100 * r + static_cast<std::int64_t>(j); }

// Every field a distinct function of id and snapshot, so misplaced rows show up.
struct Particle {
  std::int64_t id;
  int species;
  double radius;
  Vec3 x, v, w;
};

Particle particle(std::int64_t id, int snap) {
  const double g = static_cast<double>(id), s = snap;
  return {id,
          static_cast<int>(id % 3),
          0.5 + 0.01 * g,
          {g, g + 0.25, -g - s},
          {0.1 * g, 0.2 * s, -0.3},
          {s, -g, 0.125 * g}};
}

struct LocalParticles {
  std::vector<std::int64_t> id;
  std::vector<int> species;
  std::vector<double> radius;
  std::vector<Vec3> x, v, w;

  SnapshotView view() const {
    SnapshotView s;
    s.id = id;
    s.species = species;
    s.radius = radius;
    s.position = x;
    s.velocity = v;
    s.angular_velocity = w;
    s.box_length = {10, 11, 12.5};
    return s;
  }
};

LocalParticles particles_of(int r, int snap) {
  LocalParticles p;
  for (std::size_t j = 0; j < local_count(r, snap); ++j) {
    const Particle q = particle(particle_id(r, j), snap);
    p.id.push_back(q.id);
    p.species.push_back(q.species);
    p.radius.push_back(q.radius);
    p.x.push_back(q.x);
    p.v.push_back(q.v);
    p.w.push_back(q.w);
  }
  return p;
}

// All particles of a snapshot in rank order: what the file must hold.
std::vector<Particle> global_particles(int snap) {
  std::vector<Particle> all;
  for (int r = 0; r < g_size; ++r)
    for (std::size_t j = 0; j < local_count(r, snap); ++j)
      all.push_back(particle(particle_id(r, j), snap));
  return all;
}

const std::string kConfig = "[run]\nname = \"shear \\\"test\\\"\"\ndt = 1e-6 # µs\n";
const std::map<std::string, std::string> kBuild = {{"git", "abc123"}, {"compiler", "g++ 12"}};

double ts_value(int row, int col) { return 0.1 * row + col + 1.0 / 3.0; }
const std::vector<std::string> kColumns = {"time", "kinetic_energy", "stress_xy"};
double snap_time(int snap) { return 0.5 + 0.25 * snap; }

void write_reference_file(const std::string& path) {
  RunFile f(path, MPI_COMM_WORLD, kConfig, kBuild);
  for (int row = 0; row < 3; ++row) {
    std::vector<std::pair<std::string, double>> values;
    for (int c = 0; c < 3; ++c) values.emplace_back(kColumns[c], ts_value(row, c));
    f.append_time_series(values);
  }
  for (int snap = 0; snap < 2; ++snap) {
    const LocalParticles p = particles_of(g_rank, snap);
    SnapshotView view = p.view();
    view.shear_offset = 0.75 * snap;
    f.write_snapshot(1000 * snap, snap_time(snap), view);
    EXPECT_EQ(f.snapshot_count(), snap + 1);
  }
}

// ---- reading back with the serial C API -------------------------------------------------------

class Reader {
 public:
  explicit Reader(const std::string& path)
      : file_(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT)) {
    if (file_ < 0) throw std::runtime_error("cannot open " + path);
  }
  ~Reader() { H5Fclose(file_); }
  Reader(const Reader&) = delete;
  Reader& operator=(const Reader&) = delete;

  bool exists(const std::string& path) const {
    return H5Lexists(file_, path.c_str(), H5P_DEFAULT) > 0;
  }

  std::vector<hsize_t> dims(const std::string& path) const {
    const hid_t d = open(path), s = H5Dget_space(d);
    std::vector<hsize_t> out(static_cast<std::size_t>(H5Sget_simple_extent_ndims(s)));
    H5Sget_simple_extent_dims(s, out.data(), nullptr);
    H5Sclose(s);
    H5Dclose(d);
    return out;
  }

  template <class T>
  std::vector<T> read(const std::string& path, hid_t mem_type) const {
    std::size_t n = 1;
    for (hsize_t d : dims(path)) n *= d;
    std::vector<T> out(n);
    const hid_t d = open(path);
    if (n > 0) {
      EXPECT_GE(H5Dread(d, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()), 0);
    }
    H5Dclose(d);
    return out;
  }

  std::string read_string(const std::string& path) const {
    const hid_t d = open(path), t = H5Dget_type(d);
    std::string s = fixed_string(
        t, [&](void* buf) { return H5Dread(d, t, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf); });
    H5Tclose(t);
    H5Dclose(d);
    return s;
  }

  template <class T>
  std::vector<T> attribute(const std::string& obj, const std::string& name, hid_t mem_type) const {
    const hid_t a = open_attribute(obj, name), s = H5Aget_space(a);
    std::vector<T> out(static_cast<std::size_t>(H5Sget_simple_extent_npoints(s)));
    EXPECT_GE(H5Aread(a, mem_type, out.data()), 0);
    H5Sclose(s);
    H5Aclose(a);
    return out;
  }

  std::string string_attribute(const std::string& obj, const std::string& name) const {
    const hid_t a = open_attribute(obj, name), t = H5Aget_type(a);
    std::string s = fixed_string(t, [&](void* buf) { return H5Aread(a, t, buf); });
    H5Tclose(t);
    H5Aclose(a);
    return s;
  }

 private:
  hid_t open(const std::string& path) const {
    const hid_t d = H5Dopen2(file_, path.c_str(), H5P_DEFAULT);
    if (d < 0) throw std::runtime_error("no dataset " + path);
    return d;
  }
  hid_t open_attribute(const std::string& obj, const std::string& name) const {
    const hid_t a = H5Aopen_by_name(file_, obj.c_str(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT);
    if (a < 0) throw std::runtime_error("no attribute " + obj + "@" + name);
    return a;
  }
  template <class ReadFn>
  static std::string fixed_string(hid_t type, ReadFn read_into) {
    EXPECT_EQ(H5Tget_class(type), H5T_STRING);
    EXPECT_FALSE(H5Tis_variable_str(type));
    std::string buf(H5Tget_size(type), '\0');
    EXPECT_GE(read_into(buf.data()), 0);
    return buf.substr(0, buf.find('\0'));
  }

  hid_t file_;
};

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// ---- tests ------------------------------------------------------------------------------------

TEST(RunFile, WritesConfigBuildInfoAndTimeSeries) {
  const std::string path = in_dir("series.h5");
  write_reference_file(path);
  MPI_Barrier(MPI_COMM_WORLD);

  Reader r(path);
  EXPECT_EQ(r.read_string("/config"), kConfig);
  for (const auto& [key, value] : kBuild) EXPECT_EQ(r.string_attribute("/build", key), value);
  for (int c = 0; c < 3; ++c) {
    const auto column = r.read<double>("/time_series/" + kColumns[c], H5T_NATIVE_DOUBLE);
    ASSERT_EQ(column.size(), 3u) << kColumns[c];
    for (int row = 0; row < 3; ++row) EXPECT_EQ(column[row], ts_value(row, c)) << kColumns[c];
  }
}

TEST(RunFile, SnapshotsHoldAllRanksParticlesInRankOrder) {
  const std::string path = in_dir("snapshots.h5");
  write_reference_file(path);
  MPI_Barrier(MPI_COMM_WORLD);

  Reader r(path);
  for (int snap = 0; snap < 2; ++snap) {
    const std::string g = snap == 0 ? "/snapshots/00000000" : "/snapshots/00000001";
    const std::vector<Particle> want = global_particles(snap);
    const std::size_t n = want.size();

    EXPECT_EQ(r.attribute<std::int64_t>(g, "step", H5T_NATIVE_INT64),
              std::vector<std::int64_t>{1000 * snap});
    EXPECT_EQ(r.attribute<double>(g, "time", H5T_NATIVE_DOUBLE),
              std::vector<double>{snap_time(snap)});
    EXPECT_EQ(r.attribute<double>(g, "box_length", H5T_NATIVE_DOUBLE),
              (std::vector<double>{10, 11, 12.5}));
    EXPECT_EQ(r.attribute<double>(g, "shear_offset", H5T_NATIVE_DOUBLE),
              std::vector<double>{0.75 * snap});

    EXPECT_EQ(r.dims(g + "/id"), std::vector<hsize_t>{n});
    EXPECT_EQ(r.dims(g + "/position"), (std::vector<hsize_t>{n, 3}));
    const auto id = r.read<std::int64_t>(g + "/id", H5T_NATIVE_INT64);
    const auto species = r.read<int>(g + "/species", H5T_NATIVE_INT);
    const auto radius = r.read<double>(g + "/radius", H5T_NATIVE_DOUBLE);
    const auto x = r.read<double>(g + "/position", H5T_NATIVE_DOUBLE);
    const auto v = r.read<double>(g + "/velocity", H5T_NATIVE_DOUBLE);
    const auto w = r.read<double>(g + "/angular_velocity", H5T_NATIVE_DOUBLE);
    ASSERT_EQ(id.size(), n);
    for (std::size_t i = 0; i < n; ++i) {
      EXPECT_EQ(id[i], want[i].id) << g << " row " << i;
      EXPECT_EQ(species[i], want[i].species);
      EXPECT_EQ(radius[i], want[i].radius);
      for (int k = 0; k < 3; ++k) {
        EXPECT_EQ(x[3 * i + k], want[i].x[k]);
        EXPECT_EQ(v[3 * i + k], want[i].v[k]);
        EXPECT_EQ(w[3 * i + k], want[i].w[k]);
      }
    }
  }
  EXPECT_FALSE(r.exists("/snapshots/00000002"));
}

TEST(RunFile, XdmfIndexNamesEverySnapshot) {
  const std::string path = in_dir("view.h5");
  write_reference_file(path);
  MPI_Barrier(MPI_COMM_WORLD);

  ASSERT_TRUE(std::filesystem::exists(in_dir("view.xdmf")));
  const std::string xdmf = slurp(in_dir("view.xdmf"));
  for (const char* g : {"00000000", "00000001"}) {
    for (const char* d : {"position", "velocity", "angular_velocity", "radius", "species", "id"})
      EXPECT_NE(xdmf.find(std::string("view.h5:/snapshots/") + g + "/" + d), std::string::npos)
          << g << "/" << d;
  }
  EXPECT_NE(xdmf.find("view.h5:/xdmf/vertex_index"), std::string::npos);
  EXPECT_NE(xdmf.find("CollectionType=\"Temporal\""), std::string::npos);
  EXPECT_NE(xdmf.find("<Time Value=\"0.75\"/>"), std::string::npos);
  // Relative reference only, so the pair of files can be moved together.
  EXPECT_EQ(xdmf.find(g_dir), std::string::npos);
  EXPECT_FALSE(std::filesystem::exists(in_dir("view.xdmf.tmp")));

  // Vertex cells 0..N-1 for the largest snapshot; smaller ones use its first entries.
  const std::size_t n = std::max(global_particles(0).size(), global_particles(1).size());
  std::vector<std::int64_t> iota(n);
  for (std::size_t i = 0; i < n; ++i) iota[i] = static_cast<std::int64_t>(i);
  EXPECT_EQ(Reader(path).read<std::int64_t>("/xdmf/vertex_index", H5T_NATIVE_INT64), iota);
}

TEST(RunFile, MismatchedColumnsThrowNamingTheColumn) {
  const std::string path = in_dir("columns.h5");
  {
    RunFile f(path, MPI_COMM_WORLD, kConfig, {});
    f.append_time_series({{"time", 0.0}, {"energy", 1.0}});
    auto message_of = [&](const std::vector<std::pair<std::string, double>>& row) -> std::string {
      try {
        f.append_time_series(row);
      } catch (const std::invalid_argument& e) {
        return e.what();
      }
      return "no exception";
    };
    EXPECT_NE(message_of({{"time", 1.0}, {"pressure", 2.0}}).find("'pressure'"), std::string::npos);
    EXPECT_NE(message_of({{"energy", 1.0}, {"time", 2.0}}).find("'energy'"), std::string::npos);
    EXPECT_NE(message_of({{"time", 1.0}}).find("'energy'"), std::string::npos);
    EXPECT_NE(message_of({{"time", 1.0}, {"energy", 2.0}, {"extra", 3.0}}).find("'extra'"),
              std::string::npos);
    // A rejected row writes nothing; the file stays usable.
    f.append_time_series({{"time", 1.0}, {"energy", 2.0}});
  }
  MPI_Barrier(MPI_COMM_WORLD);
  Reader r(path);
  EXPECT_EQ(r.read<double>("/time_series/energy", H5T_NATIVE_DOUBLE),
            (std::vector<double>{1.0, 2.0}));
  EXPECT_EQ(r.read<double>("/time_series/time", H5T_NATIVE_DOUBLE),
            (std::vector<double>{0.0, 1.0}));
}

// Rows go to the file in batches (RunFile::Impl::kRowsPerWrite), at flushes and at close: a
// series longer than two batches, with a flush in the middle and a partial batch at the end,
// comes back whole and in order.
TEST(RunFile, TimeSeriesRowsSurviveBatchesFlushesAndClose) {
  const std::string path = in_dir("batched_rows.h5");
  const int n_rows = 150, flush_after = 70;
  {
    RunFile f(path, MPI_COMM_WORLD, kConfig, {});
    for (int row = 0; row < n_rows; ++row) {
      std::vector<std::pair<std::string, double>> values;
      for (int c = 0; c < 3; ++c) values.emplace_back(kColumns[c], ts_value(row, c));
      f.append_time_series(values);
      if (row + 1 == flush_after) f.flush();
    }
  }
  MPI_Barrier(MPI_COMM_WORLD);
  Reader r(path);
  for (int c = 0; c < 3; ++c) {
    std::vector<double> expected(n_rows);
    for (int row = 0; row < n_rows; ++row) expected[row] = ts_value(row, c);
    EXPECT_EQ(r.read<double>("/time_series/" + kColumns[c], H5T_NATIVE_DOUBLE), expected) << kColumns[c];
  }
}

TEST(RunFile, AttributesAndArraysCreateGroupsAndReplace) {
  const std::string path = in_dir("attrs.h5");
  {
    RunFile f(path, MPI_COMM_WORLD, "", {});
    f.write_attributes("/steady/fit", {{"viscosity", 2.5}}, {{"model", "bingham"}});
    f.write_attributes("/steady/fit", {{"viscosity", 3.5}, {"yield", 0.125}},
                       {{"model", "herschel-bulkley"}, {"note", ""}});
    const std::vector<double> first = {1, 2, 3, 4}, second = {0.5, -0.25};
    f.write_array("/steady/window", first);
    f.write_array("/steady/window", second);
    f.write_array("/empty", {});
  }
  MPI_Barrier(MPI_COMM_WORLD);
  Reader r(path);
  EXPECT_EQ(r.read_string("/config"), "");
  EXPECT_EQ(r.attribute<double>("/steady/fit", "viscosity", H5T_NATIVE_DOUBLE),
            std::vector<double>{3.5});
  EXPECT_EQ(r.attribute<double>("/steady/fit", "yield", H5T_NATIVE_DOUBLE),
            std::vector<double>{0.125});
  EXPECT_EQ(r.string_attribute("/steady/fit", "model"), "herschel-bulkley");
  EXPECT_EQ(r.string_attribute("/steady/fit", "note"), "");
  EXPECT_EQ(r.read<double>("/steady/window", H5T_NATIVE_DOUBLE), (std::vector<double>{0.5, -0.25}));
  EXPECT_EQ(r.dims("/empty"), std::vector<hsize_t>{0});
}

TEST(RunFile, UnequalSnapshotSpansThrowOnEveryRank) {
  RunFile f(in_dir("bad_view.h5"), MPI_COMM_WORLD, kConfig, {});
  LocalParticles p = particles_of(g_rank, 0);
  if (g_rank == 0) p.radius.pop_back();  // only one rank is wrong; all must throw together
  EXPECT_THROW(f.write_snapshot(0, 0.0, p.view()), std::invalid_argument);
  EXPECT_EQ(f.snapshot_count(), 0);
  // Still usable afterwards.
  f.write_snapshot(0, 0.0, particles_of(g_rank, 0).view());
  EXPECT_EQ(f.snapshot_count(), 1);
}

TEST(RunFile, CreateFailureNamesThePath) {
  const std::string path = in_dir("no/such/dir/run.h5");
  try {
    RunFile f(path, MPI_COMM_WORLD, kConfig, {});
    ADD_FAILURE() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
}

TEST(RunFile, XdmfPathReplacesH5Extension) {
  {
    RunFile f(in_dir("a.h5"), MPI_COMM_WORLD, "", {});
    EXPECT_EQ(f.path(), in_dir("a.h5"));
    EXPECT_EQ(f.xdmf_path(), in_dir("a.xdmf"));
  }
  RunFile g(in_dir("b.hdf"), MPI_COMM_WORLD, "", {});
  EXPECT_EQ(g.xdmf_path(), in_dir("b.hdf.xdmf"));
}

// Non-root ranks print only their failures, tagged with the rank, instead of a second report.
class RankFailurePrinter : public ::testing::EmptyTestEventListener {
  void OnTestPartResult(const ::testing::TestPartResult& r) override {
    if (r.failed())
      std::fprintf(stderr, "[rank %d] %s:%d: %s\n", g_rank, r.file_name() ? r.file_name() : "?",
                   r.line_number(), r.summary());
  }
};

std::string make_shared_temp_dir() {
  std::string dir;
  if (g_rank == 0) {
    std::string tmpl =
        (std::filesystem::temp_directory_path() / "rheodem_run_file_XXXXXX").string();
    if (!mkdtemp(tmpl.data())) MPI_Abort(MPI_COMM_WORLD, 1);
    dir = tmpl;
  }
  int n = static_cast<int>(dir.size());
  MPI_Bcast(&n, 1, MPI_INT, 0, MPI_COMM_WORLD);
  dir.resize(static_cast<std::size_t>(n));
  MPI_Bcast(dir.data(), n, MPI_CHAR, 0, MPI_COMM_WORLD);
  return dir;
}

}  // namespace
}  // namespace rheodem

int main(int argc, char** argv) {
  using namespace rheodem;
  MPI_Init(&argc, &argv);
  ::testing::InitGoogleTest(&argc, argv);
  MPI_Comm_rank(MPI_COMM_WORLD, &g_rank);
  MPI_Comm_size(MPI_COMM_WORLD, &g_size);
  if (g_rank != 0) {
    auto& listeners = ::testing::UnitTest::GetInstance()->listeners();
    delete listeners.Release(listeners.default_result_printer());
    listeners.Append(new RankFailurePrinter);
  }
  g_dir = make_shared_temp_dir();

  const int rc = test::mpi_exit_code(RUN_ALL_TESTS());
  if (g_rank == 0) std::filesystem::remove_all(g_dir);
  MPI_Finalize();
  return rc;
}
