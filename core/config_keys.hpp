#pragma once
// The declarative table of config keys: for every key its type, default, allowed values or
// range, unit and meaning. The scene readers read through a KeyReader, which takes the default
// and the range from the table, and `rheodem keys` prints the same table as Markdown
// (docs/config.md), so the reference and the validation cannot drift apart.
//
// Where a default or a range depends on other keys (dynamic friction defaults to the static
// one), the table says so in words (`derived_default`, `derived_range`) and the reader passes
// the value; a reader that passes a value for a key whose table entry has a fixed one, or asks
// for a key the table lacks, is a programming error (std::logic_error), caught by any test that
// reads a config.
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "core/config.hpp"

namespace rheodem {

enum class KeyType { number, integer, boolean, string, choice };

struct KeySpec {
  std::string key;           // dotted; "cg.<name>.width" for keys inside a [cg.NAME] table
  KeyType type = KeyType::number;
  // The default: the value (TOML text for the reference) or, where it is computed, in words.
  std::string default_text;  // "" with default_note: no fixed default
  double number_default = 0;
  std::int64_t integer_default = 0;
  bool flag_default = false;
  std::string text_default;
  bool derived_default = false;  // the reader computes the default (default_note says how)
  std::string default_note;      // e.g. "required", "= contact.friction"
  Range range;                   // numbers
  bool derived_range = false;    // the reader computes the range (range_note says how)
  std::string range_note;
  std::int64_t lo = 0, hi = std::numeric_limits<std::int64_t>::max();  // integers
  std::vector<std::string> choices;
  std::string unit_text;
  std::string meaning;

  // Builders, so a table reads as a list of declarations.
  static KeySpec number(std::string key, double fallback, Range r);
  static KeySpec number_without_default(std::string key, Range r, std::string note);
  static KeySpec integer(std::string key, std::int64_t fallback, std::int64_t lo,
                         std::int64_t hi = std::numeric_limits<std::int64_t>::max());
  static KeySpec boolean(std::string key, bool fallback);
  static KeySpec string(std::string key, std::string fallback);
  static KeySpec choice(std::string key, std::string fallback, std::vector<std::string> allowed);
  // The default is computed by the reader from other keys; `note` says how.
  KeySpec derived(std::string note) &&;
  // No default: the key is optional, required, or an alternative to another; `note` says which.
  KeySpec no_default(std::string note) &&;
  // The range depends on other keys; `note` states it as the error message does.
  KeySpec derived_range_of(std::string note) &&;
  KeySpec unit(std::string u) &&;
  KeySpec means(std::string text) &&;

  std::string type_name() const;
  std::string default_description() const;
  std::string allowed_description() const;
};

// One group of keys, e.g. the keys every scene reads, or the split-bottom scene's own.
struct KeyTable {
  std::string title;
  std::string scenes;  // which scenes read them, in words
  std::vector<KeySpec> keys;

  // The entry of `key` (a [cg.NAME] key matches "cg.<name>..."); std::logic_error if absent.
  const KeySpec& spec(const std::string& key, KeyType type) const;
};

// Reads keys of one table from a config; defaults and ranges come from the table.
class KeyReader {
 public:
  KeyReader(Config& cfg, const KeyTable& table) : cfg_(cfg), table_(table) {}

  bool has(const std::string& key) const { return cfg_.has(key); }
  double number(const std::string& key);
  double number(const std::string& key, double derived_fallback);
  double number(const std::string& key, double derived_fallback, Range derived_range);
  std::optional<double> optional_number(const std::string& key);
  double required_number(const std::string& key);
  double required_number(const std::string& key, Range derived_range);
  std::int64_t integer(const std::string& key);
  std::int64_t integer(const std::string& key, std::int64_t derived_fallback);
  bool flag(const std::string& key);
  std::string text(const std::string& key);
  std::string text(const std::string& key, const std::string& derived_fallback);
  std::string choice(const std::string& key);
  Config& config() { return cfg_; }

 private:
  const KeySpec& fixed(const std::string& key, KeyType type) const;
  const KeySpec& derived(const std::string& key, KeyType type) const;
  Config& cfg_;
  const KeyTable& table_;
};

// The tables as Markdown: the text of docs/config.md.
std::string keys_markdown(const std::vector<const KeyTable*>& tables);

}  // namespace rheodem
