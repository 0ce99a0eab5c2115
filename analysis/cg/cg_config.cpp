// [cg.<name>] tables of the scene config -> cg::Definition (see analysis/cg/cg.hpp for the meaning).
#include <cmath>

#include "analysis/cg/cg.hpp"
#include "core/config.hpp"
#include "core/config_keys.hpp"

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
void read_range(KeyReader& cfg, const std::string& prefix, const std::string& axis, bool required, double& lo,
                double& hi) {
  const auto a = cfg.optional_number(prefix + axis + "_min");
  const auto b = cfg.optional_number(prefix + axis + "_max");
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

const KeyTable& cg_keys() {
  using K = KeySpec;
  const auto axis_keys = [](const char* a) {
    const std::string ax(a);
    return std::vector<KeySpec>{
        K::integer("cg.<name>.n" + ax, 20, 1, 100000).means("nodes along " + ax + " (coordinates containing " + ax + ")"),
        K::number_without_default("cg.<name>." + ax + "_min", Range{}, "the box")
            .unit("length")
            .means("first node along " + ax + " (give " + ax + "_min and " + ax + "_max together)"),
        K::number_without_default("cg.<name>." + ax + "_max", Range{}, "the box")
            .unit("length")
            .means("last node along " + ax + ", above " + ax + "_min")};
  };
  static const KeyTable t = [&] {
    KeyTable k{"Coarse-graining: one [cg.NAME] table per field set",
               "simple shear (live) and `rheodem cg` (stored snapshots); NAME is any name",
               {
                   K::choice("cg.<name>.coordinates", "y", {"0d", "x", "y", "z", "xy", "xz", "yz", "xyz", "rz"})
                       .means("averaged-over directions are the missing ones; rz: cylindrical (r, z) about an axis"),
                   K::choice("cg.<name>.kernel", "gaussian", {"gaussian", "lucy"})
                       .means("kernel shape (Gaussian cut at 3 w, or Lucy of support w)"),
                   K::number_without_default("cg.<name>.width", Range::positive(), "required (not for 0d)")
                       .unit("length")
                       .means("kernel width w"),
               }};
    for (const char* a : {"x", "y", "z"})
      for (auto& s : axis_keys(a)) k.keys.push_back(std::move(s));
    for (KeySpec s : {
             K::integer("cg.<name>.nr", 20, 1, 100000).means("rz: nodes along r"),
             K::number("cg.<name>.r_min", 0.0, Range::non_negative()).unit("length").means("rz: first node in r"),
             K::number_without_default("cg.<name>.r_max", Range{}, "required for rz")
                 .derived_range_of("(r_min, inf)")
                 .unit("length")
                 .means("rz: last node in r"),
             K::number("cg.<name>.axis_x", 0.0, Range{}).unit("length").means("rz: x of the axis"),
             K::number("cg.<name>.axis_y", 0.0, Range{}).unit("length").means("rz: y of the axis"),
             K::number("cg.<name>.angle_degrees", 360.0, Range::left_open(0, 360))
                 .unit("degrees")
                 .means("rz: opening angle of the sector averaged over"),
             K::integer("cg.<name>.interval", Definition{}.interval, 1).means("steps between evaluations"),
             K::number_without_default("cg.<name>.interval_strain", Range::non_negative(),
                                       "alternative to `interval`")
                 .means("strain between evaluations (at least one step)"),
             K::integer("cg.<name>.start_step", 0, 0).means("steps after the phase starts before the first evaluation"),
             K::number_without_default("cg.<name>.start_strain", Range::non_negative(), "alternative to `start_step`")
                 .means("strain before the first evaluation"),
             K::integer("cg.<name>.window", 0, 0).means("evaluations per written average; 0: one average of the run"),
             K::integer("cg.<name>.quadrature_points", 8, 1, 64)
                 .means("Gauss points along each contact's branch vector for the contact stress"),
         })
      k.keys.push_back(std::move(s));
    return k;
  }();
  return t;
}

std::vector<Definition> read_definitions(Config& cfg, double mean_diameter, double particle_density,
                                         double stiffness, const std::string& unit, double steps_per_unit) {
  std::vector<Definition> out;
  KeyReader k(cfg, cg_keys());
  for (const std::string& name : cfg.subtables("cg")) {
    const std::string pre = "cg." + name + ".";
    Definition d;
    d.name = name;
    d.coordinates = coordinates_of(
        k.choice(pre + "coordinates"));
    d.kernel = k.choice(pre + "kernel") == "lucy" ? KernelShape::lucy
                                                                                         : KernelShape::gaussian;
    if (d.coordinates != Coordinates::zero_d) d.width = k.required_number(pre + "width");
    const std::string coords = name_of(d.coordinates);
    if (d.coordinates == Coordinates::rz) {
      d.nodes[0] = static_cast<int>(k.integer(pre + "nr"));
      d.nodes[2] = static_cast<int>(k.integer(pre + "nz"));
      d.lo[0] = k.number(pre + "r_min");
      d.hi[0] = k.required_number(pre + "r_max", Range::left_open(d.lo[0], INFINITY));
      read_range(k, pre, "z", true, d.lo[2], d.hi[2]);
      d.axis_x = k.number(pre + "axis_x");
      d.axis_y = k.number(pre + "axis_y");
      d.angle = k.number(pre + "angle_degrees") * std::numbers::pi / 180;
    } else {
      for (int a = 0; a < 3; ++a) {
        const std::string axis(1, "xyz"[a]);
        if (coords == "0d" || coords.find(axis) == std::string::npos) continue;
        d.nodes[a] = static_cast<int>(k.integer(pre + "n" + axis));
        read_range(k, pre, axis, false, d.lo[a], d.hi[a]);
      }
    }
    // In steps, or (where the scene has a progress unit such as strain) in that unit.
    auto steps = [&](const std::string& key, double min_steps) -> long {
      const std::string key_unit = pre + key + "_" + unit;
      if (!unit.empty() && cfg.has(key_unit)) {
        if (cfg.has(pre + key + (key == "start" ? "_step" : "")))
          throw ConfigError("config keys '" + key_unit + "' and '" + pre + key + (key == "start" ? "_step" : "") +
                            "' exclude each other: give one");
        const double v = k.required_number(key_unit);
        return std::max(static_cast<long>(min_steps), static_cast<long>(std::llround(v * steps_per_unit)));
      }
      return k.integer(pre + key + (key == "start" ? "_step" : ""));
    };
    d.interval = steps("interval", 1);
    d.start_step = steps("start", 0);
    d.window = k.integer(pre + "window");
    d.quadrature_points = static_cast<int>(k.integer(pre + "quadrature_points"));
    d.mean_diameter = mean_diameter;
    d.particle_density = particle_density;
    d.stiffness = stiffness;
    out.push_back(d);
  }
  return out;
}

}  // namespace rheodem::cg
