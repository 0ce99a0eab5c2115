#pragma once
// The collected table of a sweep: one row per finished point, the steady-state averages from
// each run file's /steady attributes beside the point's inputs. Written as CSV (the committed
// docs/results/*.csv) and HDF5 (/table/<column>); `rheodem fit` reads either.
#include <string>
#include <vector>

#include "sweeps/sweep.hpp"

namespace rheodem {

struct SweepTable {
  std::vector<std::string> variant, point;   // text columns, one entry per row
  std::vector<std::string> names;            // numeric column names
  std::vector<std::vector<double>> columns;  // columns[c][row]
  std::vector<std::string> missing, failed;  // points without a finished run file

  std::size_t rows() const { return variant.size(); }
  // Index of numeric column `name`; throws std::runtime_error listing the columns if absent.
  std::size_t index(const std::string& name) const;
  const std::vector<double>& column(const std::string& name) const { return columns[index(name)]; }
};

// Gathers every finished point of `sweep` (see point_state); a point without a finished run file
// here whose row the sweep's table holds (in_table) gets that row. Lists the others in
// missing/failed.
SweepTable collect_sweep(const Sweep& sweep);

// `base` with the rows of `update` in place of base's rows of the same point name, and update's
// other rows appended. Throws std::runtime_error if the columns differ.
SweepTable merge_tables(const SweepTable& base, const SweepTable& update);

void write_table_csv(const SweepTable& t, const std::string& path);
void write_table_hdf5(const SweepTable& t, const std::string& path, const std::string& sweep_name);
// Reads a table written by write_table_csv (".csv") or write_table_hdf5 (anything else).
SweepTable read_table(const std::string& path);

}  // namespace rheodem
