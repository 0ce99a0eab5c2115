#include "analysis/output/run_file.hpp"

#include <hdf5.h>

#include "analysis/output/hdf5_handle.hpp"
#include "parallel/exchange.hpp"

#include <algorithm>
#include <charconv>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <type_traits>

namespace rheodem {

// Vec3 arrays are handed to HDF5 as N x 3 doubles.
static_assert(sizeof(Vec3) == 3 * sizeof(double) && std::is_standard_layout_v<Vec3>);
static_assert(sizeof(int) == 4, "species is stored as int32");

namespace {

using StringPairs = std::vector<std::pair<std::string, std::string>>;
using hdf5::Handle;
using hdf5::QuietHdf5Errors;
using hdf5::hdf5_error_detail;

// MPI errors are fatal on the duplicated communicator (MPI's default handler), so MPI return
// codes are not checked below.
int mpi_rank(MPI_Comm comm) {
  int rank = 0;
  MPI_Comm_rank(comm, &rank);
  return rank;
}

// Rank 0's pairs on every rank, sent as one "key\0value\0..." string.
StringPairs broadcast(const StringPairs& pairs, MPI_Comm comm) {
  std::string packed;
  for (const auto& [key, value] : pairs) {
    packed += key;
    packed += '\0';
    packed += value;
    packed += '\0';
  }
  broadcast_string(packed, 0, comm);
  StringPairs out;
  for (std::size_t pos = 0; pos < packed.size();) {
    const std::size_t k = packed.find('\0', pos), v = packed.find('\0', k + 1);
    out.emplace_back(packed.substr(pos, k - pos), packed.substr(k + 1, v - k - 1));
    pos = v + 1;
  }
  return out;
}

// "/a/b/c" -> {"a", "b", "c"}; empty components are ignored.
std::vector<std::string> split_path(const std::string& path) {
  std::vector<std::string> parts;
  std::stringstream in(path);
  for (std::string part; std::getline(in, part, '/');)
    if (!part.empty()) parts.push_back(part);
  return parts;
}

std::string snapshot_name(long index) {
  char name[32];
  std::snprintf(name, sizeof name, "%08ld", index);
  return name;
}

// Shortest text that reads back as the same double.
std::string exact(double v) {
  char buf[32];
  return std::string(buf, std::to_chars(buf, buf + sizeof buf, v).ptr);
}

std::string xml_escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::string basename_of(const std::string& path) {
  const auto slash = path.find_last_of('/');
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

struct SnapshotRecord {
  long index;
  double time;
  hsize_t count;
};

// One DataItem referring to /snapshots/<name>/<dataset>; `width` 1 for scalars, 3 for vectors.
std::string xdmf_data_item(const std::string& h5, const std::string& group, const char* dataset,
                           const SnapshotRecord& s, int width, const char* type, int precision) {
  std::ostringstream x;
  x << "<DataItem Dimensions=\"" << s.count << (width == 3 ? " 3" : "") << "\" NumberType=\""
    << type << "\" Precision=\"" << precision << "\" Format=\"HDF\">" << h5 << ":/snapshots/"
    << group << '/' << dataset << "</DataItem>";
  return x.str();
}

// Explicit vertex cells 0..count-1: the first `count` entries of /xdmf/vertex_index, which
// holds `index_length` entries (the largest snapshot so far).
std::string xdmf_topology(const std::string& h5, const SnapshotRecord& s, hsize_t index_length) {
  std::ostringstream x;
  const std::string index = h5 + ":/xdmf/vertex_index";
  x << "        <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" << s.count
    << "\" NodesPerElement=\"1\">\n          ";
  if (s.count == index_length) {
    x << "<DataItem Dimensions=\"" << s.count
      << "\" NumberType=\"Int\" Precision=\"8\" Format=\"HDF\">" << index << "</DataItem>\n";
  } else {
    x << "<DataItem ItemType=\"HyperSlab\" Dimensions=\"" << s.count << "\">\n"
      << "            <DataItem Dimensions=\"3 1\" Format=\"XML\">0 1 " << s.count
      << "</DataItem>\n"
      << "            <DataItem Dimensions=\"" << index_length
      << "\" NumberType=\"Int\" Precision=\"8\" Format=\"HDF\">" << index << "</DataItem>\n"
      << "          </DataItem>\n";
  }
  x << "        </Topology>\n";
  return x.str();
}

std::string xdmf_grid(const std::string& h5, const SnapshotRecord& s, hsize_t index_length) {
  const std::string g = snapshot_name(s.index);
  auto attribute = [&](const char* name, bool vector, const char* type, int precision) {
    return std::string("        <Attribute Name=\"") + name + "\" AttributeType=\"" +
           (vector ? "Vector" : "Scalar") + "\" Center=\"Node\">\n          " +
           xdmf_data_item(h5, g, name, s, vector ? 3 : 1, type, precision) +
           "\n        </Attribute>\n";
  };
  std::ostringstream x;
  x << "      <Grid Name=\"snapshot_" << g << "\" GridType=\"Uniform\">\n"
    << "        <Time Value=\"" << exact(s.time) << "\"/>\n"
    << xdmf_topology(h5, s, index_length) << "        <Geometry GeometryType=\"XYZ\">\n          "
    << xdmf_data_item(h5, g, "position", s, 3, "Float", 8) << "\n        </Geometry>\n"
    << attribute("velocity", true, "Float", 8) << attribute("angular_velocity", true, "Float", 8)
    << attribute("radius", false, "Float", 8) << attribute("species", false, "Int", 4)
    << attribute("id", false, "Int", 8) << "      </Grid>\n";
  return x.str();
}

std::string xdmf_document(const std::string& h5_name, const std::vector<SnapshotRecord>& snaps,
                          hsize_t index_length) {
  const std::string h5 = xml_escape(h5_name);
  std::ostringstream x;
  x << "<?xml version=\"1.0\" ?>\n<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n"
    << "<Xdmf Version=\"3.0\" xmlns:xi=\"http://www.w3.org/2001/XInclude\">\n  <Domain>\n"
    << "    <Grid Name=\"particles\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
  // ParaView's legacy XDMF reader fails on a grid without points, so snapshots of no particles
  // are left out of the index (they stay in the .h5 file).
  for (const auto& s : snaps)
    if (s.count > 0) x << xdmf_grid(h5, s, index_length);
  x << "    </Grid>\n  </Domain>\n</Xdmf>\n";
  return x.str();
}

// HDF5 rejects a null buffer even for an empty selection, and an empty span may give one.
const void* non_null(const void* data) {
  static const std::int64_t nothing = 0;
  return data ? data : &nothing;
}

// Rows of one snapshot dataset: the global count and this rank's block.
struct Rows {
  hsize_t global, offset, local;
};

}  // namespace

struct RunFile::Impl {
  std::string path;
  MPI_Comm comm = MPI_COMM_NULL;  // our own duplicate, so our collectives never meet the caller's
  int rank = 0;
  Handle file, xfer;
  std::vector<std::string> columns;
  std::vector<Handle> column_sets;
  hsize_t series_rows = 0;  // rows written to /time_series
  // Rows appended but not yet written, row after row. Each write extends and writes every
  // column (a collective MPI-IO call each), about 1 ms for a row of SS4096's columns, so rows go
  // out kRowsPerWrite at a time, and at every flush (snapshots, checkpoints) and at close.
  std::vector<double> pending_rows;
  static constexpr std::size_t kRowsPerWrite = 64;
  std::vector<SnapshotRecord> snapshots;
  Handle vertex_index;       // /xdmf/vertex_index, created with the first non-empty snapshot
  hsize_t vertex_count = 0;  // its length

  ~Impl() { close(); }

  // --- error handling -----------------------------------------------------------------------
  [[noreturn]] void fail(const std::string& what) const {
    const std::string detail = hdf5_error_detail();
    throw std::runtime_error("RunFile '" + path + "': cannot " + what +
                             (detail.empty() ? "" : " (" + detail + ")"));
  }
  void check(herr_t status, const std::string& what) const {
    if (status < 0) fail(what);
  }
  Handle own(hid_t id, Handle::Closer closer, const std::string& what) const {
    if (id < 0) fail(what);
    return Handle(id, closer);
  }
  bool exists(hid_t loc, const std::string& name) const {
    const htri_t e = H5Lexists(loc, name.c_str(), H5P_DEFAULT);
    check(e, "look up '" + name + "'");
    return e > 0;
  }

  // --- setup and teardown -------------------------------------------------------------------
  void open(const std::string& file_path, MPI_Comm user_comm);
  void close() noexcept;
  void write_config(std::string toml);

  // --- groups, attributes, datasets ---------------------------------------------------------
  Handle group(const std::string& path_in_file);
  Handle create_group(hid_t parent, const std::string& name, bool track_order);
  Handle string_type(std::size_t length, const std::string& what) const;
  Handle create_extendible(hid_t grp, const std::string& name, hid_t file_type, hsize_t chunk,
                           const std::string& what) const;
  void put_attribute(hid_t obj, const std::string& name, hid_t file_type, hid_t mem_type,
                     const std::vector<hsize_t>& dims, const void* value);
  void put_number(hid_t obj, const std::string& name, double v);
  void put_string(hid_t obj, const std::string& name, const std::string& v);
  void write_from_root(hid_t dset, hid_t mem_type, hid_t mem_space, hid_t file_space,
                       const void* buf, const std::string& what);
  void select_block(hid_t file_space, hid_t mem_space, const hsize_t* start, const hsize_t* count,
                    bool empty, const std::string& what) const;
  void write_rows(hid_t grp, const std::string& where, const char* name, hid_t file_type,
                  hid_t mem_type, const void* data, Rows rows, hsize_t width);

  // --- the public operations ----------------------------------------------------------------
  void check_columns(const std::vector<std::pair<std::string, double>>& row) const;
  void create_columns(const std::vector<std::pair<std::string, double>>& row);
  void append_row(const std::vector<std::pair<std::string, double>>& row);
  void write_pending_rows();
  Rows snapshot_rows(const SnapshotView& s) const;
  void write_snapshot(long step, double time, const SnapshotView& s);
  void write_attributes(const std::string& grp_path,
                        const std::vector<std::pair<std::string, double>>& numbers,
                        const StringPairs& strings);
  void write_array(const std::string& dset_path, std::span<const double> values);
  Handle replaceable_parent(const std::string& dset_path, std::string& parent, std::string& name);
  void write_distributed(const std::string& dset_path, const std::vector<std::size_t>& dims,
                         std::span<const double> values);
  void grow_vertex_index(Rows r);
  void write_xdmf() const;
  void flush();
  std::string xdmf_path() const;
};

void RunFile::Impl::open(const std::string& file_path, MPI_Comm user_comm) {
  path = file_path;
  MPI_Comm_dup(user_comm, &comm);
  rank = mpi_rank(comm);
  Handle fapl = own(H5Pcreate(H5P_FILE_ACCESS), H5Pclose, "create a file access list");
  check(H5Pset_fapl_mpio(fapl, comm, MPI_INFO_NULL), "select the MPI-IO driver");
  // Metadata goes out in one collective write at flush instead of many small ones.
  check(H5Pset_coll_metadata_write(fapl, true), "enable collective metadata writes");
  file =
      own(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl), H5Fclose, "create the file");
  xfer = own(H5Pcreate(H5P_DATASET_XFER), H5Pclose, "create a transfer list");
  check(H5Pset_dxpl_mpio(xfer, H5FD_MPIO_COLLECTIVE), "select collective transfers");
}

void RunFile::Impl::close() noexcept {
  int finalized = 0;
  MPI_Finalized(&finalized);
  if (finalized) {  // HDF5 would call into the dead MPI library: leak rather than crash
    for (auto& d : column_sets) d.release();
    vertex_index.release();
    xfer.release();
    file.release();
    if (!path.empty())
      std::fprintf(stderr, "RunFile '%s': destroyed after MPI_Finalize, file not closed\n",
                   path.c_str());
    return;
  }
  try {
    if (file.get() >= 0) write_pending_rows();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "RunFile '%s': the last time-series rows were not written (%s)\n", path.c_str(), e.what());
  }
  column_sets.clear();
  vertex_index.reset();
  xfer.reset();
  if (file.get() >= 0 && file.reset() < 0)
    std::fprintf(stderr, "RunFile '%s': cannot close the file (%s)\n", path.c_str(),
                 hdf5_error_detail().c_str());
  if (comm != MPI_COMM_NULL) MPI_Comm_free(&comm);
}

Handle RunFile::Impl::string_type(std::size_t length, const std::string& what) const {
  // Fixed length with a terminating NUL: parallel HDF5 cannot write variable-length data.
  Handle type = own(H5Tcopy(H5T_C_S1), H5Tclose, "copy the string type for " + what);
  check(H5Tset_size(type, length + 1), "size the string type for " + what);
  check(H5Tset_strpad(type, H5T_STR_NULLTERM), "set string padding for " + what);
  check(H5Tset_cset(type, H5T_CSET_UTF8), "set UTF-8 for " + what);
  return type;
}

void RunFile::Impl::write_config(std::string toml) {
  broadcast_string(toml, 0, comm);
  Handle type = string_type(toml.size(), "/config");
  Handle space = own(H5Screate(H5S_SCALAR), H5Sclose, "create the /config dataspace");
  Handle dset = own(H5Dcreate2(file, "config", type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                    H5Dclose, "create /config");
  Handle mem_space = own(H5Screate(H5S_SCALAR), H5Sclose, "create the /config memory space");
  write_from_root(dset, type, mem_space, space, toml.c_str(), "write /config");
}

// Values identical on every rank are written by rank 0 alone; the others join the collective
// call with empty selections (equal bytes from every rank would only multiply the I/O).
void RunFile::Impl::write_from_root(hid_t dset, hid_t mem_type, hid_t mem_space, hid_t file_space,
                                    const void* buf, const std::string& what) {
  if (rank != 0) {
    check(H5Sselect_none(mem_space), what + ": select nothing in memory");
    check(H5Sselect_none(file_space), what + ": select nothing in the file");
  }
  check(H5Dwrite(dset, mem_type, mem_space, file_space, xfer, buf), what);
}

Handle RunFile::Impl::create_group(hid_t parent, const std::string& name, bool track_order) {
  Handle gcpl = own(H5Pcreate(H5P_GROUP_CREATE), H5Pclose, "create a group creation list");
  // Tracking creation order lets readers (h5py) list time-series columns in their given order.
  if (track_order)
    check(H5Pset_link_creation_order(gcpl, H5P_CRT_ORDER_TRACKED | H5P_CRT_ORDER_INDEXED),
          "track creation order of '" + name + "'");
  return own(H5Gcreate2(parent, name.c_str(), H5P_DEFAULT, gcpl, H5P_DEFAULT), H5Gclose,
             "create group '" + name + "'");
}

// Opens `path_in_file`, creating each missing component ("/steady/fit" creates both).
Handle RunFile::Impl::group(const std::string& path_in_file) {
  std::string prefix;
  for (const auto& part : split_path(path_in_file)) {
    prefix += "/" + part;
    if (!exists(file, prefix)) create_group(file, prefix, false);
  }
  if (prefix.empty()) prefix = "/";
  return own(H5Gopen2(file, prefix.c_str(), H5P_DEFAULT), H5Gclose, "open group '" + prefix + "'");
}

void RunFile::Impl::put_attribute(hid_t obj, const std::string& name, hid_t file_type,
                                  hid_t mem_type, const std::vector<hsize_t>& dims,
                                  const void* value) {
  const std::string what = "attribute '" + name + "'";
  const htri_t present = H5Aexists(obj, name.c_str());
  check(present, "look up " + what);
  // Replace rather than rewrite in place: the old one may have another type or length.
  if (present > 0) check(H5Adelete(obj, name.c_str()), "delete old " + what);
  Handle space = dims.empty()
                     ? own(H5Screate(H5S_SCALAR), H5Sclose, "create dataspace of " + what)
                     : own(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr),
                           H5Sclose, "create dataspace of " + what);
  Handle attr = own(H5Acreate2(obj, name.c_str(), file_type, space, H5P_DEFAULT, H5P_DEFAULT),
                    H5Aclose, "create " + what);
  check(H5Awrite(attr, mem_type, value), "write " + what);
}

void RunFile::Impl::put_number(hid_t obj, const std::string& name, double v) {
  put_attribute(obj, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, {}, &v);
}

void RunFile::Impl::put_string(hid_t obj, const std::string& name, const std::string& v) {
  Handle type = string_type(v.size(), "attribute '" + name + "'");
  put_attribute(obj, name, type, type, {}, v.c_str());
}

void RunFile::Impl::check_columns(const std::vector<std::pair<std::string, double>>& row) const {
  for (std::size_t i = 0; i < std::max(row.size(), columns.size()); ++i) {
    if (i >= row.size())
      throw std::invalid_argument("RunFile '" + path + "': time-series row lacks column '" +
                                  columns[i] + "'");
    if (i >= columns.size())
      throw std::invalid_argument("RunFile '" + path + "': time-series row has extra column '" +
                                  row[i].first + "'");
    if (row[i].first != columns[i])
      throw std::invalid_argument("RunFile '" + path + "': time-series column " +
                                  std::to_string(i) + " is '" + row[i].first + "', expected '" +
                                  columns[i] + "'");
  }
}

void RunFile::Impl::create_columns(const std::vector<std::pair<std::string, double>>& row) {
  if (row.empty()) throw std::invalid_argument("RunFile '" + path + "': empty time-series row");
  for (std::size_t i = 0; i < row.size(); ++i) {
    const std::string& name = row[i].first;
    if (name.empty() || name.find('/') != std::string::npos || name == "." ||
        std::any_of(row.begin(), row.begin() + i, [&](const auto& c) { return c.first == name; }))
      throw std::invalid_argument("RunFile '" + path + "': bad or repeated time-series column '" +
                                  name + "'");
  }
  Handle grp = exists(file, "/time_series")
                   ? own(H5Gopen2(file, "/time_series", H5P_DEFAULT), H5Gclose, "open /time_series")
                   : create_group(file, "/time_series", true);
  const hsize_t chunk = 1024;  // rows per chunk: one allocation per 1024 appends, 8 KiB each
  std::vector<Handle> sets;    // kept only once all exist, so a failure leaves no columns
  for (const auto& [name, value] : row)
    sets.push_back(create_extendible(grp, name, H5T_IEEE_F64LE, chunk, "/time_series/" + name));
  column_sets = std::move(sets);
  for (const auto& [name, value] : row) columns.push_back(name);
}

// An empty 1-D dataset that grows with H5Dset_extent (which requires chunked storage).
Handle RunFile::Impl::create_extendible(hid_t grp, const std::string& name, hid_t file_type,
                                        hsize_t chunk, const std::string& what) const {
  const hsize_t none = 0, unlimited = H5S_UNLIMITED;
  Handle space = own(H5Screate_simple(1, &none, &unlimited), H5Sclose, "create space of " + what);
  Handle dcpl = own(H5Pcreate(H5P_DATASET_CREATE), H5Pclose, "create property list of " + what);
  check(H5Pset_chunk(dcpl, 1, &chunk), "set chunking of " + what);
  return own(H5Dcreate2(grp, name.c_str(), file_type, space, H5P_DEFAULT, dcpl, H5P_DEFAULT),
             H5Dclose, "create " + what);
}

void RunFile::Impl::append_row(const std::vector<std::pair<std::string, double>>& row) {
  if (columns.empty())
    create_columns(row);
  else
    check_columns(row);
  for (const auto& c : row) pending_rows.push_back(c.second);
  if (pending_rows.size() >= kRowsPerWrite * columns.size()) write_pending_rows();
}

void RunFile::Impl::write_pending_rows() {
  if (columns.empty() || pending_rows.empty()) return;
  const hsize_t n = pending_rows.size() / columns.size(), grown = series_rows + n;
  std::vector<double> column(n);
  for (std::size_t i = 0; i < columns.size(); ++i) {
    const std::string what = "append to /time_series/" + columns[i];
    for (hsize_t r = 0; r < n; ++r) column[r] = pending_rows[r * columns.size() + i];
    check(H5Dset_extent(column_sets[i], &grown), what + ": extend");
    Handle file_space = own(H5Dget_space(column_sets[i]), H5Sclose, what + ": get space");
    check(H5Sselect_hyperslab(file_space, H5S_SELECT_SET, &series_rows, nullptr, &n, nullptr),
          what + ": select the new rows");
    Handle mem_space = own(H5Screate_simple(1, &n, nullptr), H5Sclose, what + ": memory space");
    write_from_root(column_sets[i], H5T_NATIVE_DOUBLE, mem_space, file_space, column.data(), what);
  }
  series_rows = grown;
  pending_rows.clear();
}

// One dataset of `rows.global` x `width` values (1-D when width is 1), this rank's block at
// `rows.offset`. Every rank calls this, including ranks with no rows.
void RunFile::Impl::write_rows(hid_t grp, const std::string& where, const char* name,
                               hid_t file_type, hid_t mem_type, const void* data, Rows rows,
                               hsize_t width) {
  const std::string what = where + "/" + name;
  const int ndims = width == 1 ? 1 : 2;
  const hsize_t file_dims[2] = {rows.global, width}, mem_dims[2] = {rows.local, width};
  const hsize_t start[2] = {rows.offset, 0};
  Handle file_space =
      own(H5Screate_simple(ndims, file_dims, nullptr), H5Sclose, "create the dataspace of " + what);
  Handle dset =
      own(H5Dcreate2(grp, name, file_type, file_space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
          H5Dclose, "create " + what);
  if (rows.global == 0) return;  // nothing to write, and every rank knows it
  Handle mem_space = own(H5Screate_simple(ndims, mem_dims, nullptr), H5Sclose,
                         "create the memory space of " + what);
  select_block(file_space, mem_space, start, mem_dims, rows.local == 0, what);
  check(H5Dwrite(dset, mem_type, mem_space, file_space, xfer, non_null(data)), "write " + what);
}

// This rank's block of the file space, or nothing in either space when the block is empty
// (the rank still joins the collective write).
void RunFile::Impl::select_block(hid_t file_space, hid_t mem_space, const hsize_t* start,
                                 const hsize_t* count, bool empty, const std::string& what) const {
  if (empty) {
    check(H5Sselect_none(mem_space), "select nothing in memory for " + what);
    check(H5Sselect_none(file_space), "select nothing in " + what);
  } else {
    check(H5Sselect_hyperslab(file_space, H5S_SELECT_SET, start, nullptr, count, nullptr),
          "select this rank's block of " + what);
  }
}

// Global count and this rank's offset; validates the view on every rank at once, so that a bad
// view on one rank makes all of them throw instead of leaving the others in a collective call.
Rows RunFile::Impl::snapshot_rows(const SnapshotView& s) const {
  const std::size_t n = s.id.size();
  const bool consistent = s.species.size() == n && s.radius.size() == n && s.position.size() == n &&
                          s.velocity.size() == n && s.angular_velocity.size() == n;
  std::int64_t local[2] = {static_cast<std::int64_t>(n), consistent ? 0 : 1}, total[2];
  std::int64_t offset = 0;
  MPI_Allreduce(local, total, 2, MPI_INT64_T, MPI_SUM, comm);
  MPI_Exscan(local, &offset, 1, MPI_INT64_T, MPI_SUM, comm);
  if (rank == 0) offset = 0;  // MPI_Exscan leaves rank 0's result undefined
  if (total[1] > 0)
    throw std::invalid_argument("RunFile '" + path + "': snapshot arrays differ in length on " +
                                std::to_string(total[1]) + " rank(s)" +
                                (consistent ? "" : ", including this one"));
  return {static_cast<hsize_t>(total[0]), static_cast<hsize_t>(offset), n};
}

void RunFile::Impl::write_snapshot(long step, double time, const SnapshotView& s) {
  const Rows r = snapshot_rows(s);
  const long index = static_cast<long>(snapshots.size());
  const std::string where = "/snapshots/" + snapshot_name(index);
  Handle grp = group(where);
  const std::int64_t step64 = step;
  const double box[3] = {s.box_length.x, s.box_length.y, s.box_length.z};
  put_attribute(grp, "step", H5T_STD_I64LE, H5T_NATIVE_INT64, {}, &step64);
  put_number(grp, "time", time);
  put_attribute(grp, "box_length", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, {3}, box);
  put_number(grp, "shear_offset", s.shear_offset);

  const auto f64 = H5T_IEEE_F64LE;
  const auto dbl = H5T_NATIVE_DOUBLE;
  write_rows(grp, where, "id", H5T_STD_I64LE, H5T_NATIVE_INT64, s.id.data(), r, 1);
  write_rows(grp, where, "species", H5T_STD_I32LE, H5T_NATIVE_INT, s.species.data(), r, 1);
  write_rows(grp, where, "radius", f64, dbl, s.radius.data(), r, 1);
  write_rows(grp, where, "position", f64, dbl, s.position.data(), r, 3);
  write_rows(grp, where, "velocity", f64, dbl, s.velocity.data(), r, 3);
  write_rows(grp, where, "angular_velocity", f64, dbl, s.angular_velocity.data(), r, 3);
  grp.reset();
  grow_vertex_index(r);

  // The XDMF index may only name snapshots that are on disk, or a killed run's index would
  // point into a file HDF5 cannot open.
  flush();
  snapshots.push_back({index, time, r.global});
  write_xdmf();
}

// ParaView's Xdmf3 readers make no cells from an implicit Polyvertex topology, so the default
// representation would show nothing; the XDMF therefore lists vertex cells 0..N-1 explicitly.
// One extendible dataset serves every snapshot (each uses its first N entries), grown when a
// snapshot is larger than all before it.
void RunFile::Impl::grow_vertex_index(Rows r) {
  if (r.global <= vertex_count) return;
  const std::string what = "/xdmf/vertex_index";
  if (vertex_index.get() < 0) {
    // Chunks near the first snapshot's size: few chunks for big runs, little waste for small.
    const hsize_t chunk = std::clamp<hsize_t>(r.global, 1024, 65536);
    vertex_index = create_extendible(group("/xdmf"), "vertex_index", H5T_STD_I64LE, chunk, what);
  }
  check(H5Dset_extent(vertex_index, &r.global), "extend " + what);
  // Each rank fills the new entries inside its own block, so no rank builds the whole range.
  const hsize_t lo = std::max(r.offset, vertex_count), hi = r.offset + r.local;
  const hsize_t n = hi > lo ? hi - lo : 0;
  std::vector<std::int64_t> index(n);
  for (hsize_t i = 0; i < n; ++i) index[i] = static_cast<std::int64_t>(lo + i);
  Handle file_space = own(H5Dget_space(vertex_index), H5Sclose, "get space of " + what);
  Handle mem_space =
      own(H5Screate_simple(1, &n, nullptr), H5Sclose, "create memory space of " + what);
  select_block(file_space, mem_space, &lo, &n, n == 0, what);
  check(
      H5Dwrite(vertex_index, H5T_NATIVE_INT64, mem_space, file_space, xfer, non_null(index.data())),
      "write " + what);
  vertex_count = r.global;
}

void RunFile::Impl::write_attributes(const std::string& grp_path,
                                     const std::vector<std::pair<std::string, double>>& numbers,
                                     const StringPairs& strings) {
  Handle grp = group(grp_path);
  for (const auto& [name, value] : numbers) put_number(grp, name, value);
  for (const auto& [name, value] : broadcast(strings, comm)) put_string(grp, name, value);
}

// The parent group of dset_path (created if missing), with any earlier dataset of that name
// removed so it can be written anew; `parent` and `name` are the two parts of the path.
Handle RunFile::Impl::replaceable_parent(const std::string& dset_path, std::string& parent, std::string& name) {
  auto parts = split_path(dset_path);
  if (parts.empty()) throw std::invalid_argument("RunFile '" + path + "': no dataset name in '" + dset_path + "'");
  name = parts.back();
  parts.pop_back();
  parent.clear();
  for (const auto& p : parts) parent += "/" + p;
  Handle grp = group(parent);
  if (exists(grp, name)) check(H5Ldelete(grp, name.c_str(), H5P_DEFAULT), "replace " + dset_path);
  return grp;
}

void RunFile::Impl::write_array(const std::string& dset_path, std::span<const double> values) {
  std::string parent, name;
  Handle grp = replaceable_parent(dset_path, parent, name);
  // Rank 0 holds the whole array, every other rank an empty block.
  const hsize_t n = values.size();
  const Rows r{n, 0, rank == 0 ? n : 0};
  write_rows(grp, parent, name.c_str(), H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, values.data(), r, 1);
}

void RunFile::Impl::write_distributed(const std::string& dset_path, const std::vector<std::size_t>& dims,
                                      std::span<const double> values) {
  if (dims.empty()) throw std::invalid_argument("RunFile '" + path + "': no shape for '" + dset_path + "'");
  std::size_t total = 1;
  for (std::size_t d : dims) total *= d;
  if (total != values.size())
    throw std::invalid_argument("RunFile '" + path + "': " + dset_path + " has " + std::to_string(values.size()) +
                                " values for a shape of " + std::to_string(total));
  std::string parent, name;
  Handle grp = replaceable_parent(dset_path, parent, name);
  int size = 1;
  MPI_Comm_size(comm, &size);
  const std::vector<hsize_t> file_dims(dims.begin(), dims.end());
  const hsize_t rows = file_dims[0], row_size = total / std::max<std::size_t>(rows, 1);
  const hsize_t first = rows * rank / size, last = rows * (rank + 1) / size;
  std::vector<hsize_t> start(dims.size(), 0), count = file_dims;
  start[0] = first;
  count[0] = last - first;
  const int nd = static_cast<int>(dims.size());
  Handle file_space = own(H5Screate_simple(nd, file_dims.data(), nullptr), H5Sclose, "create the dataspace of " + dset_path);
  Handle dset = own(H5Dcreate2(grp, name.c_str(), H5T_IEEE_F64LE, file_space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                    H5Dclose, "create " + dset_path);
  if (total == 0) return;
  Handle mem_space = own(H5Screate_simple(nd, count.data(), nullptr), H5Sclose, "create the memory space of " + dset_path);
  select_block(file_space, mem_space, start.data(), count.data(), count[0] == 0, dset_path);
  check(H5Dwrite(dset, H5T_NATIVE_DOUBLE, mem_space, file_space, xfer, non_null(values.data() + first * row_size)),
        "write " + dset_path);
}

void RunFile::Impl::flush() {
  write_pending_rows();
  check(H5Fflush(file, H5F_SCOPE_GLOBAL), "flush");
}

std::string RunFile::Impl::xdmf_path() const {
  const std::string ext = ".h5";
  if (path.size() > ext.size() && path.compare(path.size() - ext.size(), ext.size(), ext) == 0)
    return path.substr(0, path.size() - ext.size()) + ".xdmf";
  return path + ".xdmf";
}

// Rank 0 writes the index to a temporary file and renames it over the old one, so a run killed
// mid-write still leaves a complete index. All ranks learn the outcome and throw together.
void RunFile::Impl::write_xdmf() const {
  const std::string target = xdmf_path(), temp = target + ".tmp";
  int ok = 1;
  if (rank == 0) {
    std::ofstream out(temp, std::ios::trunc);
    out << xdmf_document(basename_of(path), snapshots, vertex_count);
    out.close();
    ok = out.good() && std::rename(temp.c_str(), target.c_str()) == 0;
  }
  MPI_Bcast(&ok, 1, MPI_INT, 0, comm);
  if (!ok) throw std::runtime_error("RunFile '" + path + "': cannot write '" + target + "'");
}

// --- public interface -----------------------------------------------------------------------

RunFile::RunFile(const std::string& path, MPI_Comm comm, const std::string& config_toml,
                 const std::map<std::string, std::string>& build_info)
    : impl_(std::make_unique<Impl>()) {
  QuietHdf5Errors quiet;
  impl_->open(path, comm);
  impl_->write_config(config_toml);
  impl_->write_attributes("/build", {}, StringPairs(build_info.begin(), build_info.end()));
  impl_->create_group(impl_->file, "/snapshots", false);
}

RunFile::~RunFile() {
  QuietHdf5Errors quiet;
  try {
    int finalized = 0;
    MPI_Finalized(&finalized);
    if (!finalized) impl_->write_xdmf();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
  }
  impl_.reset();
}

void RunFile::append_time_series(const std::vector<std::pair<std::string, double>>& row) {
  QuietHdf5Errors quiet;
  impl_->append_row(row);
}

void RunFile::write_snapshot(long step, double time, const SnapshotView& s) {
  QuietHdf5Errors quiet;
  impl_->write_snapshot(step, time, s);
}

void RunFile::write_attributes(const std::string& group,
                               const std::vector<std::pair<std::string, double>>& numbers,
                               const std::vector<std::pair<std::string, std::string>>& strings) {
  QuietHdf5Errors quiet;
  impl_->write_attributes(group, numbers, strings);
}

void RunFile::write_array(const std::string& path, std::span<const double> values) {
  QuietHdf5Errors quiet;
  impl_->write_array(path, values);
}

void RunFile::write_distributed(const std::string& path, const std::vector<std::size_t>& dims,
                                std::span<const double> values) {
  QuietHdf5Errors quiet;
  impl_->write_distributed(path, dims, values);
}

int RunFile::rank() const { return impl_->rank; }

void RunFile::flush() {
  QuietHdf5Errors quiet;
  impl_->flush();
}

const std::string& RunFile::path() const { return impl_->path; }
std::string RunFile::xdmf_path() const { return impl_->xdmf_path(); }
long RunFile::snapshot_count() const { return static_cast<long>(impl_->snapshots.size()); }

}  // namespace rheodem
