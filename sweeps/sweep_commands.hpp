#pragma once
// `rheodem sweep plan|status|collect`: the sweep subcommands, called from app/main.cpp.
#include <string>

namespace rheodem {

struct SweepPlanOptions {
  std::string exe = "rheodem";     // program name the printed commands start with
  std::string output_dir;          // replaces the sweep file's output_dir when non-empty
  std::string table;               // replaces the sweep file's sweep.table when non-empty
  bool pending_only = false;       // only points that are not finished
  long point = -1;                 // >= 0: only this point (SLURM array index); with pending_only,
                                   // nothing if it is finished
  bool count = false;              // print the number of points only
  bool tsv = false;                // runner format: INDEX<TAB>NAME<TAB>RUN_FILE<TAB>FAILURE_MARKER<TAB>COMMAND, no comments
  double seconds_per_particle_step = 2.4e-7;  // for the cost estimate (docs/sweeps.md)
};

int sweep_plan(const std::string& sweep_file, const SweepPlanOptions& o);
int sweep_status(const std::string& sweep_file, const std::string& output_dir, const std::string& table = "");
// Writes the table to `h5` (and `csv` when non-empty): the finished run files' rows and, for
// points without one here, the rows the sweep's table holds. Returns 3 if `require_complete` and
// some point is missing or failed.
int sweep_collect(const std::string& sweep_file, const std::string& output_dir, const std::string& h5,
                  const std::string& csv, bool require_complete, const std::string& table = "");
// `rheodem sweep record`: writes the rows of the finished points (only point `point` if >= 0)
// into the sweep's table, replacing their earlier rows and keeping every other row (other sweeps'
// rows first, then this sweep's in point order); the table is
// locked (TABLE.lock) and replaced atomically, so parallel runners can record at once.
int sweep_record(const std::string& sweep_file, const std::string& output_dir, const std::string& table, long point);

// `rheodem fit TABLE`: fits every model to every variant of the table, prints the constants
// +- errors and writes them to `h5` (default TABLE_fit.h5) and `json` when non-empty.
int fit_command(const std::string& table, const std::string& h5, const std::string& json, double I_max,
                double p_star_max);

}  // namespace rheodem
