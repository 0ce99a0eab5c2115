#include "core/config.hpp"

#include <cmath>
#include <fstream>
#include <sstream>

#include <toml++/toml.h>

namespace rheodem {

std::string format_number(double v, int digits) {
  std::ostringstream s;
  s.precision(digits);
  s << v;
  return s.str();
}

namespace {

std::vector<std::string> split_key(const std::string& key) {
  std::vector<std::string> parts;
  std::stringstream ss(key);
  std::string part;
  while (std::getline(ss, part, '.')) parts.push_back(part);
  return parts;
}

// The node's kind with its article ("an integer"), for messages.
const char* type_name(const toml::node& n) {
  switch (n.type()) {
    case toml::node_type::table: return "a table";
    case toml::node_type::array: return "an array";
    case toml::node_type::string: return "a string";
    case toml::node_type::integer: return "an integer";
    case toml::node_type::floating_point: return "a number";
    case toml::node_type::boolean: return "a boolean";
    default: return "a date/time";
  }
}

std::string describe_value(const toml::node& n) {
  std::ostringstream s;
  if (auto str = n.as_string())
    s << '"' << str->get() << '"';
  else if (n.is_table())
    s << "a table";
  else if (n.is_array())
    s << "an array";
  else
    n.visit([&](auto&& el) { s << el; });
  return s.str();
}

// Inserts value at a dotted path, creating tables on the way.
template <class V>
void insert_at(toml::table& root, const std::string& key, V&& value) {
  auto parts = split_key(key);
  toml::table* t = &root;
  for (std::size_t i = 0; i + 1 < parts.size(); ++i) {
    if (auto* existing = t->get(parts[i]); !existing || !existing->is_table())
      t->insert_or_assign(parts[i], toml::table{});
    t = t->get(parts[i])->as_table();
  }
  t->insert_or_assign(parts.back(), std::forward<V>(value));
}

void collect_leaf_keys(const toml::table& t, const std::string& prefix, std::vector<std::string>& out) {
  for (auto&& [k, v] : t) {
    const std::string key = prefix.empty() ? std::string(k.str()) : prefix + "." + std::string(k.str());
    if (auto sub = v.as_table())
      collect_leaf_keys(*sub, key, out);
    else
      out.push_back(key);
  }
}

}  // namespace

bool Range::contains(double v) const {
  if (!std::isfinite(v)) return false;
  if (lo_open ? !(v > lo) : !(v >= lo)) return false;
  if (hi_open ? !(v < hi) : !(v <= hi)) return false;
  return true;
}

std::string Range::describe() const {
  std::string s = lo_open ? "(" : "[";
  s += std::isinf(lo) ? "-inf" : format_number(lo);
  s += ", ";
  s += std::isinf(hi) ? "inf" : format_number(hi);
  s += hi_open || std::isinf(hi) ? ")" : "]";
  return s;
}

struct Config::Impl {
  toml::table root;
  toml::table resolved;
  std::set<std::string> used;

  const toml::node* find(const std::string& key) const {
    auto view = root.at_path(key);
    return view.node();
  }
};

Config::Config() : impl_(std::make_unique<Impl>()) {}
Config::Config(Config&&) noexcept = default;
Config& Config::operator=(Config&&) noexcept = default;
Config::~Config() = default;

Config Config::from_file(const std::string& path, const std::vector<std::string>& overrides) {
  std::ifstream in(path);
  if (!in) throw ConfigError("cannot open config file '" + path + "'");
  std::stringstream ss;
  ss << in.rdbuf();
  return from_string(ss.str(), overrides, path);
}

Config Config::from_string(const std::string& text, const std::vector<std::string>& overrides,
                           const std::string& source) {
  Config c;
  c.source_ = source;
  try {
    c.impl_->root = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    std::ostringstream s;
    s << source << ":" << e.source().begin.line << ":" << e.source().begin.column
      << ": TOML syntax error: " << e.description();
    throw ConfigError(s.str());
  }
  for (const std::string& o : overrides) {
    const auto eq = o.find('=');
    if (eq == std::string::npos || eq == 0)
      throw ConfigError("--set '" + o + "': expected key=value, e.g. --set contact.restitution=0.9");
    const std::string key = o.substr(0, eq), value = o.substr(eq + 1);
    toml::table parsed;
    try {
      parsed = toml::parse("v = " + value);
    } catch (const toml::parse_error&) {
      // Bare words are taken as strings: --set output.file=run.h5
      parsed = toml::table{{"v", value}};
    }
    insert_at(c.impl_->root, key, *parsed.get("v"));
  }
  return c;
}

bool Config::has(const std::string& key) const { return impl_->find(key) != nullptr; }

double Config::require_double(const std::string& key, Range r) {
  auto v = optional_double(key, r);
  if (!v) throw ConfigError("config key '" + key + "' is required: a number in " + r.describe());
  return *v;
}

std::optional<double> Config::optional_double(const std::string& key, Range r) {
  const toml::node* n = impl_->find(key);
  if (!n) return std::nullopt;
  impl_->used.insert(key);
  auto v = n->value<double>();
  if (!v || n->is_boolean())
    throw ConfigError("config key '" + key + "' = " + describe_value(*n) + " is " + type_name(*n) +
                      ": a number in " + r.describe() + " is expected");
  if (!r.contains(*v))
    throw ConfigError("config key '" + key + "' = " + format_number(*v) + " is out of range: allowed " +
                      r.describe());
  insert_at(impl_->resolved, key, *v);
  return v;
}

double Config::get_double(const std::string& key, double fallback, Range r) {
  if (auto v = optional_double(key, r)) return *v;
  insert_at(impl_->resolved, key, fallback);
  return fallback;
}

std::int64_t Config::get_int(const std::string& key, std::int64_t fallback, std::int64_t lo, std::int64_t hi) {
  const toml::node* n = impl_->find(key);
  std::int64_t v = fallback;
  if (n) {
    impl_->used.insert(key);
    auto iv = n->as_integer();
    std::optional<double> dv = n->is_floating_point() ? n->value<double>() : std::nullopt;
    if (iv)
      v = iv->get();
    else if (dv && std::floor(*dv) == *dv && std::abs(*dv) < 9e15)
      v = static_cast<std::int64_t>(*dv);  // 1e6 written as a float is still a whole number
    else
      throw ConfigError("config key '" + key + "' = " + describe_value(*n) + " is " + type_name(*n) +
                        ": a whole number in [" + std::to_string(lo) + ", " + std::to_string(hi) + "] is expected");
    if (v < lo || v > hi)
      throw ConfigError("config key '" + key + "' = " + std::to_string(v) + " is out of range: allowed [" +
                        std::to_string(lo) + ", " + std::to_string(hi) + "]");
  }
  insert_at(impl_->resolved, key, v);
  return v;
}

bool Config::get_bool(const std::string& key, bool fallback) {
  const toml::node* n = impl_->find(key);
  bool v = fallback;
  if (n) {
    impl_->used.insert(key);
    auto b = n->as_boolean();
    if (!b)
      throw ConfigError("config key '" + key + "' = " + describe_value(*n) + " is " + type_name(*n) +
                        ": true or false is expected");
    v = b->get();
  }
  insert_at(impl_->resolved, key, v);
  return v;
}

std::string Config::get_string(const std::string& key, const std::string& fallback) {
  const toml::node* n = impl_->find(key);
  std::string v = fallback;
  if (n) {
    impl_->used.insert(key);
    auto s = n->as_string();
    if (!s)
      throw ConfigError("config key '" + key + "' = " + describe_value(*n) + " is " + type_name(*n) +
                        ": a string is expected");
    v = s->get();
  }
  insert_at(impl_->resolved, key, v);
  return v;
}

std::string Config::get_choice(const std::string& key, const std::string& fallback,
                               const std::vector<std::string>& allowed) {
  const std::string v = get_string(key, fallback);
  for (const std::string& a : allowed)
    if (v == a) return v;
  std::string list;
  for (const std::string& a : allowed) list += std::string(list.empty() ? "" : ", ") + "\"" + a + "\"";
  throw ConfigError("config key '" + key + "' = \"" + v + "\" is not allowed: choose one of " + list);
}

void Config::record_derived(const std::string& key, double value) {
  insert_at(impl_->resolved, "derived." + key, value);
}

std::vector<std::string> Config::subtables(const std::string& key) const {
  std::vector<std::string> names;
  const toml::node* n = impl_->find(key);
  if (!n) return names;
  const toml::table* t = n->as_table();
  if (!t)
    throw ConfigError("config key '" + key + "' = " + describe_value(*n) + " is " + type_name(*n) +
                      ": allowed is a table of tables ([" + key + ".NAME])");
  for (auto&& [k, v] : *t) {
    if (!v.is_table())
      throw ConfigError("config key '" + key + "." + std::string(k.str()) + "' = " + describe_value(v) + " is " +
                        type_name(v) + ": allowed is a table ([" + key + "." + std::string(k.str()) + "])");
    names.emplace_back(k.str());
  }
  return names;
}

void Config::reject_unknown_keys() const {
  std::vector<std::string> keys;
  collect_leaf_keys(impl_->root, "", keys);
  std::string unknown;
  for (const auto& k : keys)
    if (!impl_->used.count(k)) unknown += (unknown.empty() ? "'" : ", '") + k + "'";
  if (!unknown.empty())
    throw ConfigError("unknown config key(s) in " + source_ + ": " + unknown +
                      " (misspelt, or not used by this scene; see the scene's default config for the keys it takes)");
}

std::string Config::resolved_toml() const {
  std::ostringstream s;
  s << impl_->resolved;
  return s.str();
}

}  // namespace rheodem
