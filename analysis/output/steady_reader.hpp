#pragma once
// Reads a finished run file's /steady attributes (serial HDF5, read-only), for the sweep's
// status and collect steps.
#include <map>
#include <optional>
#include <string>

namespace rheodem {

struct SteadyAttributes {
  std::map<std::string, double> numbers;
  std::map<std::string, std::string> strings;
  // The number `key`, or NaN when the run file lacks it.
  double get(const std::string& key) const;
};

// nullopt if the file does not exist, cannot be opened (e.g. still being written) or has no
// /steady group.
std::optional<SteadyAttributes> read_steady_attributes(const std::string& path);

}  // namespace rheodem
