#pragma once
// Typed access to a TOML scene file (toml++, Debian libtomlplusplus-dev).
//
// Every read names its key, its default and its allowed range; every value read, defaulted or
// not, goes into the resolved config that the run stores in its output. After the scene has
// read what it needs, any key left unread is an error, so a typo never passes silently.
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

namespace rheodem {

// A number as error messages and summaries print it.
std::string format_number(double v, int digits = 12);

struct ConfigError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Allowed interval for a number; open or closed ends.
struct Range {
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  bool lo_open = false, hi_open = false;
  static Range positive() { return {0, std::numeric_limits<double>::infinity(), true, false}; }
  static Range non_negative() { return {0, std::numeric_limits<double>::infinity(), false, false}; }
  static Range closed(double a, double b) { return {a, b, false, false}; }
  static Range left_open(double a, double b) { return {a, b, true, false}; }
  static Range open(double a, double b) { return {a, b, true, true}; }
  static Range at_least(double a) { return {a, std::numeric_limits<double>::infinity(), false, false}; }
  bool contains(double v) const;
  std::string describe() const;
};

class Config {
 public:
  // `overrides` are "dotted.key=value" strings, value in TOML syntax ("1e-3", "true", "'text'").
  static Config from_file(const std::string& path, const std::vector<std::string>& overrides = {});
  static Config from_string(const std::string& text, const std::vector<std::string>& overrides = {},
                            const std::string& source = "<string>");
  Config(Config&&) noexcept;
  Config& operator=(Config&&) noexcept;
  ~Config();

  bool has(const std::string& key) const;
  double get_double(const std::string& key, double fallback, Range r = {});
  double require_double(const std::string& key, Range r = {});
  std::optional<double> optional_double(const std::string& key, Range r = {});
  std::int64_t get_int(const std::string& key, std::int64_t fallback, std::int64_t lo = 0,
                       std::int64_t hi = std::numeric_limits<std::int64_t>::max());
  bool get_bool(const std::string& key, bool fallback);
  std::string get_string(const std::string& key, const std::string& fallback);
  std::string get_choice(const std::string& key, const std::string& fallback,
                         const std::vector<std::string>& allowed);

  // Names of the sub-tables of table `key` ([key.NAME] in TOML), sorted; empty if `key`
  // is absent. ConfigError if `key` or one of its entries is not a table.
  std::vector<std::string> subtables(const std::string& key) const;

  // Records a value the program derived, so the resolved config shows it (under "derived").
  void record_derived(const std::string& key, double value);

  // Throws ConfigError listing every key that no reader asked for.
  void reject_unknown_keys() const;
  // The config as the run used it: every value read, with defaults filled in, as TOML.
  std::string resolved_toml() const;
  const std::string& source() const { return source_; }

 private:
  Config();
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::string source_;
};

}  // namespace rheodem
