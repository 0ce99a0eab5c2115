// [cg.<name>] tables of the scene config -> cg::Definition (see analysis/cg.hpp for the meaning).
#include <cmath>

#include "analysis/cg.hpp"
#include "core/config.hpp"

namespace rheodem::cg {

namespace {

Coordinates coordinates_of(const std::string& s) {
  static const std::pair<const char*, Coordinates> table[] = {
      {"0d", Coordinates::zero_d}, {"x", Coordinates::x},   {"y", Coordinates::y},   {"z", Coordinates::z},
      {"xy", Coordinates::xy},     {"xz", Coordinates::xz}, {"yz", Coordinates::yz}, {"xyz", Coordinates::xyz},
      {"rz", Coordinates::rz}};
  for (const auto& [name, c] : table)
    if (s == name) return c;
  return Coordinates::zero_d;  // get_choice has rejected anything else
}

// A node range [min, max] along `axis`; both keys or neither (the axis then spans the box).
void read_range(Config& cfg, const std::string& prefix, const std::string& axis, bool required, double& lo,
                double& hi) {
  const auto a = cfg.optional_double(prefix + axis + "_min");
  const auto b = cfg.optional_double(prefix + axis + "_max");
  if (!a && !b && !required) return;
  if (!a || !b)
    throw ConfigError("config keys '" + prefix + axis + "_min' and '" + prefix + axis + "_max' must be given together" +
                      (required ? " (required for these coordinates)" : ""));
  if (!(*b > *a))
    throw ConfigError("config key '" + prefix + axis + "_max' = " + format_number(*b) + " is out of range: allowed (" +
                      format_number(*a) + ", inf), above " + axis + "_min");
  lo = *a;
  hi = *b;
}

}  // namespace

std::vector<Definition> read_definitions(Config& cfg, double mean_diameter, double particle_density,
                                         double stiffness, const std::string& unit, double steps_per_unit) {
  std::vector<Definition> out;
  for (const std::string& name : cfg.subtables("cg")) {
    const std::string pre = "cg." + name + ".";
    Definition d;
    d.name = name;
    d.coordinates = coordinates_of(
        cfg.get_choice(pre + "coordinates", "y", {"0d", "x", "y", "z", "xy", "xz", "yz", "xyz", "rz"}));
    d.kernel = cfg.get_choice(pre + "kernel", "gaussian", {"gaussian", "lucy"}) == "lucy" ? KernelShape::lucy
                                                                                         : KernelShape::gaussian;
    if (d.coordinates != Coordinates::zero_d) d.width = cfg.require_double(pre + "width", Range::positive());
    const std::string coords = name_of(d.coordinates);
    if (d.coordinates == Coordinates::rz) {
      d.nodes[0] = static_cast<int>(cfg.get_int(pre + "nr", 20, 1, 100000));
      d.nodes[2] = static_cast<int>(cfg.get_int(pre + "nz", 20, 1, 100000));
      d.lo[0] = cfg.get_double(pre + "r_min", 0.0, Range::non_negative());
      d.hi[0] = cfg.require_double(pre + "r_max", Range::left_open(d.lo[0], INFINITY));
      read_range(cfg, pre, "z", true, d.lo[2], d.hi[2]);
      d.axis_x = cfg.get_double(pre + "axis_x", 0.0);
      d.axis_y = cfg.get_double(pre + "axis_y", 0.0);
      d.angle = cfg.get_double(pre + "angle_degrees", 360.0, Range::left_open(0, 360)) * std::numbers::pi / 180;
    } else {
      for (int a = 0; a < 3; ++a) {
        const std::string axis(1, "xyz"[a]);
        if (coords == "0d" || coords.find(axis) == std::string::npos) continue;
        d.nodes[a] = static_cast<int>(cfg.get_int(pre + "n" + axis, 20, 1, 100000));
        read_range(cfg, pre, axis, false, d.lo[a], d.hi[a]);
      }
    }
    // In steps, or (where the scene has a progress unit such as strain) in that unit.
    auto steps = [&](const std::string& key, long fallback, double min_steps) -> long {
      const std::string key_unit = pre + key + "_" + unit;
      if (!unit.empty() && cfg.has(key_unit)) {
        if (cfg.has(pre + key + (key == "start" ? "_step" : "")))
          throw ConfigError("config keys '" + key_unit + "' and '" + pre + key + (key == "start" ? "_step" : "") +
                            "' exclude each other: give one");
        const double v = cfg.get_double(key_unit, 0, Range::non_negative());
        return std::max(static_cast<long>(min_steps), static_cast<long>(std::llround(v * steps_per_unit)));
      }
      return cfg.get_int(pre + key + (key == "start" ? "_step" : ""), fallback, static_cast<long>(min_steps));
    };
    d.interval = steps("interval", Definition{}.interval, 1);
    d.start_step = steps("start", 0, 0);
    d.window = cfg.get_int(pre + "window", 0, 0);
    d.quadrature_points = static_cast<int>(cfg.get_int(pre + "quadrature_points", 8, 1, 64));
    d.mean_diameter = mean_diameter;
    d.particle_density = particle_density;
    d.stiffness = stiffness;
    out.push_back(d);
  }
  return out;
}

}  // namespace rheodem::cg
