#include "core/config_keys.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace rheodem {

namespace {

const char* kind_name(KeyType t) {
  switch (t) {
    case KeyType::number: return "number";
    case KeyType::integer: return "integer";
    case KeyType::boolean: return "boolean";
    case KeyType::string: return "string";
    case KeyType::choice: return "choice";
  }
  return "?";
}

// "cg.profile_y.width" -> "cg.<name>.width": the keys of a [cg.NAME] table share one entry.
std::string table_key(const std::string& key) {
  if (key.rfind("cg.", 0) != 0) return key;
  const auto dot = key.find('.', 3);
  return dot == std::string::npos ? key : "cg.<name>" + key.substr(dot);
}

std::string quoted(const std::string& s) { return "\"" + s + "\""; }

// Markdown cells must not contain a bare '|'.
std::string cell(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '|') out += '\\';
    out += c;
  }
  return out;
}

}  // namespace

KeySpec KeySpec::number(std::string key, double fallback, Range r) {
  KeySpec s;
  s.key = std::move(key);
  s.type = KeyType::number;
  s.number_default = fallback;
  s.default_text = format_number(fallback, 6);
  s.range = r;
  return s;
}

KeySpec KeySpec::number_without_default(std::string key, Range r, std::string note) {
  return number(std::move(key), 0, r).no_default(std::move(note));
}

KeySpec KeySpec::integer(std::string key, std::int64_t fallback, std::int64_t lo, std::int64_t hi) {
  KeySpec s;
  s.key = std::move(key);
  s.type = KeyType::integer;
  s.integer_default = fallback;
  s.default_text = std::to_string(fallback);
  s.lo = lo;
  s.hi = hi;
  return s;
}

KeySpec KeySpec::boolean(std::string key, bool fallback) {
  KeySpec s;
  s.key = std::move(key);
  s.type = KeyType::boolean;
  s.flag_default = fallback;
  s.default_text = fallback ? "true" : "false";
  return s;
}

KeySpec KeySpec::string(std::string key, std::string fallback) {
  KeySpec s;
  s.key = std::move(key);
  s.type = KeyType::string;
  s.default_text = quoted(fallback);
  s.text_default = std::move(fallback);
  return s;
}

KeySpec KeySpec::choice(std::string key, std::string fallback, std::vector<std::string> allowed) {
  KeySpec s = string(std::move(key), std::move(fallback));
  s.type = KeyType::choice;
  s.choices = std::move(allowed);
  return s;
}

KeySpec KeySpec::derived(std::string note) && {
  derived_default = true;
  default_text.clear();
  default_note = std::move(note);
  return std::move(*this);
}

KeySpec KeySpec::no_default(std::string note) && {
  default_text.clear();
  default_note = std::move(note);
  return std::move(*this);
}

KeySpec KeySpec::derived_range_of(std::string note) && {
  derived_range = true;
  range_note = std::move(note);
  return std::move(*this);
}

KeySpec KeySpec::unit(std::string u) && {
  unit_text = std::move(u);
  return std::move(*this);
}

KeySpec KeySpec::means(std::string text) && {
  meaning = std::move(text);
  return std::move(*this);
}

std::string KeySpec::type_name() const { return kind_name(type); }

std::string KeySpec::default_description() const {
  if (!default_text.empty()) return "`" + default_text + "`";
  return default_note;
}

std::string KeySpec::allowed_description() const {
  if (derived_range) return range_note;
  switch (type) {
    case KeyType::number:
      return std::isinf(range.lo) && std::isinf(range.hi) ? "any number" : range.describe();
    case KeyType::integer: {
      std::ostringstream o;  // (not string concatenation: GCC 12 warns falsely, -Wrestrict)
      if (hi == std::numeric_limits<std::int64_t>::max())
        o << ">= " << lo;
      else
        o << "[" << lo << ", " << hi << "]";
      return o.str();
    }
    case KeyType::boolean: return "true, false";
    case KeyType::string: return "any string";
    case KeyType::choice: {
      std::string list;
      for (const auto& c : choices) list += (list.empty() ? "" : ", ") + quoted(c);
      return list;
    }
  }
  return "";
}

const KeySpec& KeyTable::spec(const std::string& key, KeyType type) const {
  const std::string k = table_key(key);
  for (const KeySpec& s : keys)
    if (s.key == k) {
      if (s.type != type)
        throw std::logic_error("config key table '" + title + "': '" + k + "' is a " + s.type_name() +
                               ", read as a " + kind_name(type));
      return s;
    }
  throw std::logic_error("config key table '" + title + "' has no entry for '" + k + "'");
}

const KeySpec& KeyReader::fixed(const std::string& key, KeyType type) const {
  const KeySpec& s = table_.spec(key, type);
  if (s.derived_default || s.derived_range)
    throw std::logic_error("config key '" + s.key + "': its default or range is derived, so the reader must pass it");
  return s;
}

const KeySpec& KeyReader::derived(const std::string& key, KeyType type) const {
  const KeySpec& s = table_.spec(key, type);
  if (!s.derived_default && s.default_text.empty() == false)
    throw std::logic_error("config key '" + s.key + "' has the fixed default " + s.default_text +
                           " in its table: the reader must not pass another");
  return s;
}

double KeyReader::number(const std::string& key) {
  const KeySpec& s = fixed(key, KeyType::number);
  if (s.default_text.empty()) throw std::logic_error("config key '" + s.key + "' has no default");
  return cfg_.get_double(key, s.number_default, s.range);
}

double KeyReader::number(const std::string& key, double derived_fallback) {
  const KeySpec& s = derived(key, KeyType::number);
  if (s.derived_range) throw std::logic_error("config key '" + s.key + "': its range is derived, so the reader must pass it");
  return cfg_.get_double(key, derived_fallback, s.range);
}

double KeyReader::number(const std::string& key, double derived_fallback, Range derived_range) {
  const KeySpec& s = derived(key, KeyType::number);
  if (!s.derived_range) throw std::logic_error("config key '" + s.key + "' has a fixed range in its table");
  return cfg_.get_double(key, derived_fallback, derived_range);
}

std::optional<double> KeyReader::optional_number(const std::string& key) {
  const KeySpec& s = table_.spec(key, KeyType::number);
  if (s.derived_range) throw std::logic_error("config key '" + s.key + "': its range is derived, so the reader must pass it");
  return cfg_.optional_double(key, s.range);
}

double KeyReader::required_number(const std::string& key) {
  const KeySpec& s = table_.spec(key, KeyType::number);
  if (s.derived_range) throw std::logic_error("config key '" + s.key + "': its range is derived, so the reader must pass it");
  return cfg_.require_double(key, s.range);
}

double KeyReader::required_number(const std::string& key, Range derived_range) {
  const KeySpec& s = table_.spec(key, KeyType::number);
  if (!s.derived_range) throw std::logic_error("config key '" + s.key + "' has a fixed range in its table");
  return cfg_.require_double(key, derived_range);
}

std::int64_t KeyReader::integer(const std::string& key) {
  const KeySpec& s = fixed(key, KeyType::integer);
  return cfg_.get_int(key, s.integer_default, s.lo, s.hi);
}

std::int64_t KeyReader::integer(const std::string& key, std::int64_t derived_fallback) {
  const KeySpec& s = derived(key, KeyType::integer);
  return cfg_.get_int(key, derived_fallback, s.lo, s.hi);
}

bool KeyReader::flag(const std::string& key) {
  const KeySpec& s = fixed(key, KeyType::boolean);
  return cfg_.get_bool(key, s.flag_default);
}

std::string KeyReader::text(const std::string& key) {
  const KeySpec& s = fixed(key, KeyType::string);
  return cfg_.get_string(key, s.text_default);
}

std::string KeyReader::text(const std::string& key, const std::string& derived_fallback) {
  derived(key, KeyType::string);
  return cfg_.get_string(key, derived_fallback);
}

std::string KeyReader::choice(const std::string& key) {
  const KeySpec& s = fixed(key, KeyType::choice);
  return cfg_.get_choice(key, s.text_default, s.choices);
}

std::string keys_markdown(const std::vector<const KeyTable*>& tables) {
  std::ostringstream o;
  o << "# Config reference\n\n"
    << "Every key of a scene config, as `rheodem keys` prints it from the table the config reader validates\n"
    << "against (regenerate this page with `build/rheodem keys > docs/config.md`; the test `config_reference`\n"
    << "fails when the two differ). A key not listed here is an error, and so is a value outside its range.\n"
    << "Keys are TOML: `[contact]` then `stiffness = 1e8`, or on the command line\n"
    << "`--set contact.stiffness=1e8`. Ranges: `(` and `)` exclude the end, `[` and `]` include it.\n"
    << "Units: the simple-shear scene is unit-free (any consistent set; `default.toml` uses\n"
    << "d = 2.2, k = 1e8, rho = 2000), the split-bottom scene uses SI units.\n";
  for (const KeyTable* t : tables) {
    o << "\n## " << t->title << "\n\n" << "Read by: " << t->scenes << ".\n\n";
    o << "| key | type | default | allowed | unit | meaning |\n|---|---|---|---|---|---|\n";
    for (const KeySpec& s : t->keys)
      o << "| `" << s.key << "` | " << s.type_name() << " | " << cell(s.default_description()) << " | "
        << cell(s.allowed_description()) << " | " << cell(s.unit_text) << " | " << cell(s.meaning) << " |\n";
  }
  return o.str();
}

}  // namespace rheodem
