#include "sweeps/sweep.hpp"

#include <cstdio>
#include <filesystem>
#include <set>
#include <sstream>

#include <toml++/toml.h>

#include "analysis/output/steady_reader.hpp"
#include "sweeps/sweep_table.hpp"
#include "core/config.hpp"
#include "cases/scene_config.hpp"

namespace rheodem {

namespace {

// "key=value" with the value in TOML syntax, as `rheodem run --set` takes it.
std::string set_string(const std::string& key, const toml::node& value) {
  std::ostringstream s;
  if (auto v = value.as_floating_point()) s << key << "=" << format_number(v->get(), 12);
  else if (auto i = value.as_integer()) s << key << "=" << i->get();
  else if (auto b = value.as_boolean()) s << key << "=" << (b->get() ? "true" : "false");
  else if (auto t = value.as_string()) s << key << "=\"" << t->get() << "\"";
  else throw ConfigError("sweep key '" + key + "': a --set value must be a number, boolean or string");
  return s.str();
}

// The `set` table at `where` ("sweep.set", "variant[1].set") as --set strings.
std::vector<std::string> read_sets(const toml::table& parent, const std::string& where) {
  std::vector<std::string> out;
  const toml::node* n = parent.get("set");
  if (!n) return out;
  const toml::table* t = n->as_table();
  if (!t) throw ConfigError("sweep key '" + where + "' must be a table of scene keys, e.g. { \"run.strain\" = 3.0 }");
  for (const auto& [k, v] : *t) {
    if (v.is_table()) throw ConfigError("sweep key '" + where + "." + std::string(k.str()) +
                                        "': write dotted scene keys in quotes, e.g. { \"particles.count\" = 2048 }");
    out.push_back(set_string(std::string(k.str()), v));
  }
  return out;
}

std::string required_string(const toml::table& t, const std::string& key, const std::string& where) {
  const toml::node* n = t.get(key);
  if (!n || !n->is_string()) throw ConfigError("sweep key '" + where + "." + key + "' is required: a string");
  return n->as_string()->get();
}

double positive_number(const toml::node& n, const std::string& where) {
  const auto v = n.value<double>();
  if (!v) throw ConfigError("sweep key '" + where + "' is not a number: a positive number is required");
  if (!(*v > 0)) throw ConfigError("sweep key '" + where + "' = " + format_number(*v) + " is out of range: allowed (0, inf)");
  return *v;
}

// A non-empty array of positive numbers, or an empty vector if the key is absent.
std::vector<double> positive_list(const toml::table& t, const std::string& key, const std::string& where) {
  std::vector<double> out;
  const toml::node* n = t.get(key);
  if (!n) return out;
  const toml::array* a = n->as_array();
  if (!a || a->empty()) throw ConfigError("sweep key '" + where + "." + key + "' must be a non-empty array of positive numbers");
  for (std::size_t i = 0; i < a->size(); ++i)
    out.push_back(positive_number(*a->get(i), where + "." + key + "[" + std::to_string(i) + "]"));
  return out;
}

std::string short_number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

SweepPoint make_point(const std::string& variant, const std::string& config, bool by_rate, double rate, double p_star) {
  SweepPoint p;
  p.variant = variant;
  p.config = config;
  p.rate_key = by_rate ? "shear.shear_rate" : "shear.inertial_number";
  p.rate = rate;
  p.p_star = p_star;
  p.name = variant + (by_rate ? "_gd" : "_I") + short_number(rate) + "_ps" + short_number(p_star);
  return p;
}

// The (rate, p*) points of one variant: the grid rate x p_star, then the `points` list.
std::vector<SweepPoint> variant_points(const toml::table& v, const std::string& where, const std::string& name,
                                       const std::string& config) {
  std::vector<SweepPoint> out;
  const std::vector<double> I = positive_list(v, "inertial_number", where);
  const std::vector<double> rate = positive_list(v, "shear_rate", where);
  const std::vector<double> ps = positive_list(v, "p_star", where);
  if (!I.empty() && !rate.empty())
    throw ConfigError("sweep keys '" + where + ".inertial_number' and '" + where + ".shear_rate': give one of them, not both");
  if ((!I.empty() || !rate.empty()) != !ps.empty())
    throw ConfigError("sweep key '" + where + "': a grid needs both p_star and one of inertial_number or shear_rate");
  const bool by_rate = !rate.empty();
  for (double r : by_rate ? rate : I)
    for (double p : ps) out.push_back(make_point(name, config, by_rate, r, p));
  if (const toml::node* n = v.get("points")) {
    const toml::array* a = n->as_array();
    if (!a) throw ConfigError("sweep key '" + where + ".points' must be an array of tables {inertial_number|shear_rate, p_star}");
    for (std::size_t i = 0; i < a->size(); ++i) {
      const std::string w = where + ".points[" + std::to_string(i) + "]";
      const toml::table* t = a->get(i)->as_table();
      if (!t || !t->get("p_star") || (t->get("inertial_number") != nullptr) == (t->get("shear_rate") != nullptr))
        throw ConfigError("sweep key '" + w + "' must be a table with p_star and exactly one of inertial_number or shear_rate");
      const bool r = t->get("shear_rate") != nullptr;
      out.push_back(make_point(name, config, r, positive_number(*t->get(r ? "shear_rate" : "inertial_number"), w),
                               positive_number(*t->get("p_star"), w + ".p_star")));
    }
  }
  if (out.empty()) throw ConfigError("sweep key '" + where + "' has no points: give a grid (p_star with inertial_number or shear_rate) or points");
  return out;
}

// The --set that imposes the point's rate. The base config names its rate as either
// shear.inertial_number or shear.shear_rate, and a run takes only one of them, so a rate given
// under the other key is converted: I = shear_rate / sqrt(p/rho) * d, p from the point's p*.
std::string rate_set(const SweepPoint& p, const std::vector<std::string>& sets) {
  const std::string other = p.rate_key == "shear.shear_rate" ? "shear.inertial_number" : "shear.shear_rate";
  Config base = Config::from_file(p.config, sets);
  if (!base.has(other)) return p.rate_key + "=" + format_number(p.rate, 17);
  const SceneConfig s = read_scene_config(base);
  const double pressure_rate = s.shear_rate / s.inertial_number;  // sqrt(p/rho)/d of this point
  const double converted = p.rate_key == "shear.shear_rate" ? p.rate / pressure_rate : p.rate * pressure_rate;
  return other + "=" + format_number(converted, 17);
}

// Resolves a point's full scene config (validating it) and records what the table needs.
void resolve(SweepPoint& p) {
  std::vector<std::string> sets = p.sets;
  sets.push_back("output.file=\"" + p.run_file + "\"");
  Config cfg = Config::from_file(p.config, sets);
  SceneConfig s;
  try {
    s = read_scene_config(cfg);
  } catch (const ConfigError& e) {
    throw ConfigError("sweep point " + p.name + ": " + e.what());
  }
  p.particles = s.particles.count;
  p.polydispersity = s.particles.polydispersity;
  p.mean_diameter = s.particles.mean_diameter;
  p.shear_rate = s.shear_rate;
  p.inertial_number = s.inertial_number;
  p.strain = s.strain;
  p.steps = s.strain / (s.shear_rate * s.dt);
  p.min_strain = s.steady_min_strain;
  p.window_strain = s.steady_window_strain;
  p.target_mu = s.steady_target.mu;
  p.target_phi = s.steady_target.phi;
  p.target_C = s.steady_target.C;
}

// Marks the points whose row the sweep's table holds (a table that does not exist yet holds none).
void mark_tabled_points(Sweep& sw) {
  if (sw.table.empty() || !std::filesystem::exists(sw.table)) return;
  const SweepTable t = read_table(sw.table);
  const std::set<std::string> names(t.point.begin(), t.point.end());
  for (SweepPoint& p : sw.points) p.in_table = names.count(p.name) > 0;
}

}  // namespace

Sweep read_sweep(const std::string& path, const std::string& output_dir, const std::string& table) {
  toml::table root;
  try {
    root = toml::parse_file(path);
  } catch (const toml::parse_error& e) {
    std::ostringstream s;
    s << "sweep file '" << path << "': " << e.description() << " at line " << e.source().begin.line << ", column "
      << e.source().begin.column;
    throw ConfigError(s.str());
  }
  for (const auto& [k, v] : root)
    if (k.str() != "sweep" && k.str() != "variant")
      throw ConfigError("sweep file '" + path + "': unknown table '" + std::string(k.str()) + "' (allowed: [sweep], [[variant]])");
  const toml::table* head = root["sweep"].as_table();
  if (!head) throw ConfigError("sweep file '" + path + "' needs a [sweep] table with name and output_dir");
  for (const auto& [k, v] : *head)
    if (k.str() != "name" && k.str() != "output_dir" && k.str() != "set" && k.str() != "table")
      throw ConfigError("unknown sweep key 'sweep." + std::string(k.str()) + "' (allowed: name, output_dir, set, table)");
  Sweep sw;
  sw.source = path;
  sw.name = required_string(*head, "name", "sweep");
  sw.output_dir = output_dir.empty() ? required_string(*head, "output_dir", "sweep") : output_dir;
  const std::vector<std::string> common = read_sets(*head, "sweep.set");
  sw.table = table.empty() && head->get("table") ? required_string(*head, "table", "sweep") : table;
  if (!sw.table.empty() && !sw.table.ends_with(".csv"))
    throw ConfigError("sweep key 'sweep.table' = \"" + sw.table + "\": allowed a CSV file (ending in .csv), the committed table");

  const toml::array* variants = root["variant"].as_array();
  if (!variants || variants->empty()) throw ConfigError("sweep file '" + path + "' needs at least one [[variant]]");
  std::set<std::string> names;
  for (std::size_t i = 0; i < variants->size(); ++i) {
    const std::string where = "variant[" + std::to_string(i) + "]";
    const toml::table* v = variants->get(i)->as_table();
    if (!v) throw ConfigError("sweep key '" + where + "' must be a table");
    for (const auto& [k, val] : *v)
      if (std::set<std::string_view>{"name", "config", "inertial_number", "shear_rate", "p_star", "points", "set"}.count(k.str()) == 0)
        throw ConfigError("unknown sweep key '" + where + "." + std::string(k.str()) +
                          "' (allowed: name, config, inertial_number, shear_rate, p_star, points, set)");
    const std::string name = required_string(*v, "name", where);
    const std::string config = required_string(*v, "config", where);
    if (!std::filesystem::exists(config))
      throw ConfigError("sweep key '" + where + ".config' = \"" + config + "\": no such file (paths are relative to the working directory)");
    std::vector<std::string> sets = common;
    for (auto& s : read_sets(*v, where + ".set")) sets.push_back(s);
    for (SweepPoint& p : variant_points(*v, where, name, config)) {
      if (!names.insert(p.name).second) throw ConfigError("sweep point " + p.name + " appears twice");
      p.sets = sets;
      p.sets.push_back("shear.p_star=" + format_number(p.p_star, 12));
      p.sets.push_back(rate_set(p, p.sets));
      p.run_file = (std::filesystem::path(sw.output_dir) / (p.name + ".h5")).string();
      resolve(p);
      sw.points.push_back(std::move(p));
    }
  }
  mark_tabled_points(sw);
  return sw;
}

double estimated_core_seconds(const SweepPoint& p, double seconds_per_particle_step) {
  const double preparation_steps = 6000;  // isotropic compression, measured 3500-9500 steps
  return seconds_per_particle_step * static_cast<double>(p.particles) * (p.steps + preparation_steps);
}

double estimated_core_seconds(const SweepPoint& p, double seconds_per_particle_step, double strain) {
  SweepPoint shorter = p;
  shorter.steps = p.strain > 0 ? p.steps * strain / p.strain : p.steps;
  return estimated_core_seconds(shorter, seconds_per_particle_step);
}

std::string run_command_line(const SweepPoint& p, const std::string& exe) {
  std::string line = exe + " run " + p.config;
  for (const std::string& s : p.sets) line += " --set " + (s.find('"') == std::string::npos ? s : "'" + s + "'");
  // --resume: an interrupted point continues from its newest checkpoint, if one is here.
  return line + " -o " + p.run_file + " --resume";
}

const char* to_string(PointState s) {
  switch (s) {
    case PointState::finished: return "finished";
    case PointState::in_table: return "in_table";
    case PointState::failed: return "failed";
    case PointState::missing: return "missing";
  }
  return "?";
}

std::string failure_marker(const SweepPoint& p) {
  return (std::filesystem::path(p.run_file).parent_path() / (p.name + ".failed")).string();
}

PointState point_state(const SweepPoint& p) {
  if (read_steady_attributes(p.run_file)) return PointState::finished;
  if (p.in_table) return PointState::in_table;
  std::error_code ec;
  return std::filesystem::exists(failure_marker(p), ec) ? PointState::failed : PointState::missing;
}

}  // namespace rheodem
