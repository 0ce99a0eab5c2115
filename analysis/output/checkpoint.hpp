#pragma once
// Checkpoints: everything a run needs to continue exactly, in one HDF5 file.
//
// Exactness: the time loop rebuilds its pair list only when particles have moved far enough,
// and a rebuild sorts the particles in space, builds the halo and the list. A restart repeats
// the *last* rebuild of the checkpointed run from what it depended on (positions at that
// rebuild and the cell then), then sets positions and cell to their current values: particle
// order, ghosts, pair list and contact histories are then what the uninterrupted run had, and
// the forces of the checkpointed step are restored rather than recomputed. So a checkpoint
// can be written after any step, and with the same ranks and threads the continuation is
// bitwise identical. With another rank count every rank reads the whole particle set, keeps
// what lies in its sub-box (contact histories travel with the particle that owns them) and
// the run continues correctly but not bitwise (sums run in another order).
//
// Layout (format "rheodem checkpoint", format_version 2):
//   / attributes        format, format_version, rheodem_version, step, time, ranks, threads,
//                       particles, histories
//   /config             the resolved TOML config of the run
//   /particles/*        id, species, radius, mass, inv_mass, inv_inertia, x_at_build,
//                       position, velocity, angular_velocity, force, torque (N or N x 3),
//                       history_count (contacts stored with each particle); rows in rank
//                       order, attribute rank_counts
//   /histories/*        owner, partner (ids; -1 - k: wall k of a ForceContribution), tangential,
//                       rolling (H x 3), torsion, max_overlap (H)
//   /cell/now, /cell/at_build   attributes of PeriodicCell::State (wedge_opening: 0 for a cuboid)
//   /simulation         attributes last_contacts, dataset last_virial (9)
//   /state              what scenes and observers add (CheckpointExtras): attributes for
//                       numbers and strings, datasets for arrays
//
// Writing is atomic: rank 0 writes NAME.tmp, flushes and fsyncs it, then renames it over NAME;
// a crash (even kill -9) during the write leaves every earlier checkpoint as it was.
#include <mpi.h>

#include <cstdint>
#include <functional>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/periodic_cell.hpp"
#include "core/particles.hpp"
#include "engine/simulation.hpp"

namespace rheodem {

// Version 2 dropped the cell's "length_drift" (a sum that nothing read) from /cell/* and from the
// cell values of the coarse-graining windows, and always holds wedge_opening. Version 1 files are
// converted as they are read (read_file in checkpoint.cpp); any other version is rejected with
// the file's path, its version and the versions read.
inline constexpr int kCheckpointFormatVersion = 2;
inline constexpr int kOldestConvertedCheckpointVersion = 1;

// A checkpoint that cannot be used: missing, truncated, another format version, not a
// checkpoint, or inconsistent. The message names the file and the problem.
struct CheckpointError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Named values scenes and observers store (stress-control integral, time-series
// accumulators, scene phase, output counters). Identical on all ranks; rank 0's are written.
struct CheckpointExtras {
  std::map<std::string, double> numbers;
  std::map<std::string, std::string> strings;
  std::map<std::string, std::vector<double>> arrays;
  // Each throws CheckpointError naming the key when it is missing.
  double number(const std::string& key) const;
  // A value that checkpoints of older builds lack: `fallback` when it is missing.
  double number_or(const std::string& key, double fallback) const;
  const std::string& string(const std::string& key) const;
  const std::vector<double>& array(const std::string& key) const;
};

struct CheckpointData {
  // This rank's owned particles (after read_checkpoint: the particles this rank starts with).
  // x holds the positions at the last rebuild, history_first/history_store the contacts.
  Particles particles;
  std::vector<Vec3> position_now;  // same order as particles
  PeriodicCell::State cell_now, cell_at_build;
  double time = 0;
  long step = 0;
  Mat3 last_virial;
  long last_contacts = 0;
  int ranks = 1, threads = 1;  // of the run that wrote it (a thread team's members count as ranks)
  // After read_checkpoint, when a rank got the whole set: the writer's particles per rank (its
  // blocks of rows), so that a thread team of as many members can hand each its own block
  // (member_part). Empty otherwise.
  std::vector<std::int64_t> block_counts;
  std::string config_toml;
  CheckpointExtras extras;
};

// This rank's part of the state after the current step (local, no communication).
CheckpointData capture_checkpoint(const Simulation& sim);
// The same into `d`, reusing its storage: no allocation, and so no fresh pages to fault in, once
// d has held a state of this size (RunGuard keeps the last good state at every invariant check).
void capture_checkpoint(const Simulation& sim, CheckpointData& d);

// Collective over `comm`: gathers to rank 0, which writes `path` atomically. Throws
// std::runtime_error (on every rank) naming the path if the write fails.
void write_checkpoint(const std::string& path, const CheckpointData& d, MPI_Comm comm);

// Collective over the ranks of `dom` (MPI ranks as above, or the members of a thread team: member
// 0 joins the members' parts in member order, one block per member, and writes through `comm`).
void write_checkpoint(const std::string& path, const CheckpointData& d, const Domain& dom, MPI_Comm comm);

// Member `member`'s part of a checkpoint read whole (read_checkpoint on one rank), for a thread
// team of `members`: its own block when the writer had as many ranks or members, else all of it.
CheckpointData member_part(const CheckpointData& d, int member, int members);

// Collective: rank 0 reads and validates `path`; every rank then gets its block when the rank
// count is the one that wrote the file, else the whole particle set (the Simulation keeps what
// lies in its sub-box). Throws CheckpointError on every rank.
CheckpointData read_checkpoint(const std::string& path, MPI_Comm comm);

// Reads and validates the whole file in this process only (no MPI): for tools and fuzzing.
CheckpointData read_checkpoint_serial(const std::string& path);

// A Simulation continuing from `d` (moves the particles out of d). `before_rebuild` adds what
// the repeated rebuild needs, e.g. the force contributions whose wall-contact histories the
// checkpoint holds (ForceContribution::restore_histories takes them back during the rebuild).
Simulation resume_simulation(CheckpointData& d, const ContactParams& contact, double dt, double skin,
                             Domain domain, const std::function<void(Simulation&)>& before_rebuild = {});

// Throws CheckpointError if the checkpoint's config differs from `config_toml` in anything
// but [output], [checkpoint] and [run] (a longer run may continue from a shorter one).
void check_restart_config(const std::string& checkpoint_toml, const std::string& config_toml, const std::string& path);

// Checkpoint files beside an output file: OUT.h5 -> OUT.ckpt.<step, 12 digits>.h5.
class CheckpointFiles {
 public:
  CheckpointFiles(const std::string& output_file, int keep);
  std::string path_for(long step) const;
  // Collective: writes the checkpoint of `d` and removes all but the newest `keep`.
  void write(const CheckpointData& d, MPI_Comm comm) const;
  // The same over the ranks of `dom` (write_checkpoint with a Domain).
  void write(const CheckpointData& d, const Domain& dom, MPI_Comm comm) const;
  // Existing checkpoint paths, newest (highest step) first.
  std::vector<std::string> existing() const;

 private:
  std::string dir_, prefix_;
  int keep_;
};

// Collective: the newest checkpoint beside `output_file` that reads without error ("" if none).
// Unreadable ones are reported on stderr (rank 0) and left alone.
std::string newest_valid_checkpoint(const std::string& output_file, MPI_Comm comm);

}  // namespace rheodem
