#pragma once
// The HDF5 output file of one run, written in parallel through the MPI-IO driver, plus an XDMF
// index beside it so ParaView can play the snapshots back.
//
// Layout:
//   /config                    the resolved TOML configuration (one fixed-length string)
//   /build                     group; build information as string attributes
//   /time_series/<column>      one extendible 1-D double dataset per column, one entry per row
//   /snapshots/NNNNNNNN        one group per snapshot: attributes step, time, box_length,
//                              shear_offset; datasets id, species, radius (N), position,
//                              velocity, angular_velocity (N x 3), rows in rank order
//   /xdmf/vertex_index         0, 1, ..., N-1 for the largest snapshot: the XDMF index's vertex
//                              cells (ParaView's Xdmf3 readers make none by themselves)
//   anything else              through write_attributes / write_array
//
// Every member function except path(), xdmf_path() and snapshot_count() is collective over the
// communicator given to the constructor: all ranks call it, in the same order, with the same
// names. Strings that end up in the file (config, build info, string attributes) are taken from
// rank 0, because a length that differs between ranks would corrupt the file's metadata.
// The object must be destroyed before MPI_Finalize.
#include <mpi.h>

#include <cstdint>
#include <map>
#include <memory>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "core/vec3.hpp"

namespace rheodem {

// This rank's owned particles; all spans must have the same length (possibly 0).
struct SnapshotView {
  std::span<const std::int64_t> id;
  std::span<const int> species;
  std::span<const double> radius;
  std::span<const Vec3> position, velocity, angular_velocity;
  Vec3 box_length;  // written as attributes of the snapshot group
  double shear_offset = 0;
};

class RunFile {
 public:
  // Creates (truncating) `path`, writes /config and the attributes of /build.
  // Throws std::runtime_error naming the path on failure.
  RunFile(const std::string& path, MPI_Comm comm, const std::string& config_toml,
          const std::map<std::string, std::string>& build_info);
  // Closes the file and rewrites the XDMF index; reports problems on stderr, never throws.
  ~RunFile();
  RunFile(const RunFile&) = delete;
  RunFile& operator=(const RunFile&) = delete;

  // Appends one row to /time_series. Values must be identical on all ranks (rank 0's are
  // written). The first call fixes the columns; later rows must repeat their names in the same
  // order, else std::invalid_argument naming the offending column (and nothing is written).
  void append_time_series(const std::vector<std::pair<std::string, double>>& row);

  // Writes /snapshots/NNNNNNNN (index = snapshot_count()), each rank its own particles as a
  // contiguous block in rank order; ranks with no particles must still call. Then flushes the
  // file and rewrites the XDMF index, so a run killed later keeps this snapshot viewable.
  // Throws std::invalid_argument (on every rank) if some rank's spans differ in length.
  void write_snapshot(long step, double time, const SnapshotView& s);

  // Creates `group` (and missing parents, e.g. "/steady") and sets the attributes on it,
  // replacing attributes of the same name.
  void write_attributes(const std::string& group,
                        const std::vector<std::pair<std::string, double>>& numbers,
                        const std::vector<std::pair<std::string, std::string>>& strings = {});

  // Writes the 1-D double dataset `path` (e.g. "/steady/window"), creating missing parent
  // groups and replacing an existing dataset. Values must be identical on all ranks.
  void write_array(const std::string& path, std::span<const double> values);

  // Writes the double dataset `path` of shape `dims` (row-major), replacing an existing one.
  // Every rank holds the same full array; each writes its own block of the first dimension
  // (collective), so large fields are written in parallel. Used by coarse graining (analysis/cg).
  void write_distributed(const std::string& path, const std::vector<std::size_t>& dims,
                         std::span<const double> values);

  // Pushes everything written so far to disk, so a killed run keeps it.
  void flush();

  const std::string& path() const;
  std::string xdmf_path() const;  // path with ".h5" replaced by ".xdmf" (or ".xdmf" appended)
  long snapshot_count() const;
  int rank() const;  // this process's rank in the file's communicator

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;  // keeps hdf5.h out of every file that writes output
};

}  // namespace rheodem
