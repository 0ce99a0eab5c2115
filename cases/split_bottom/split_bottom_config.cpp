#include <cmath>
#include <numbers>
#include <sstream>

#include "cases/split_bottom/split_bottom.hpp"

namespace rheodem {

namespace {
std::string num(double v) { return format_number(v, 6); }
constexpr double kTwoPi = 2.0 * std::numbers::pi;
}  // namespace

SplitBottomConfig read_split_bottom_config(Config& cfg) {
  SplitBottomConfig c;
  const bool count_given = cfg.has("particles.count");
  const bool height_given = cfg.has("geometry.fill_height");
  if (count_given && height_given)
    throw ConfigError("config keys 'particles.count' and 'geometry.fill_height' contradict each other: give only one "
                      "(N follows from H and H from N)");
  c.common = read_scene_inputs(cfg);
  if (c.common.type != "split_bottom")
    throw ConfigError("scene.type = \"" + c.common.type + "\": the split-bottom reader needs \"split_bottom\"");
  const double d = c.common.particles.mean_diameter;
  c.inner_radius = cfg.get_double("geometry.inner_radius", 0.0147, Range::positive());
  c.outer_radius = cfg.get_double("geometry.outer_radius", 0.110, Range::positive());
  c.split_radius = cfg.get_double("geometry.split_radius", 0.085, Range::positive());
  if (!(c.inner_radius < c.split_radius && c.split_radius < c.outer_radius))
    throw ConfigError("config: geometry needs inner_radius < split_radius < outer_radius (got " + num(c.inner_radius) +
                      ", " + num(c.split_radius) + ", " + num(c.outer_radius) + ")");
  const double degrees = cfg.get_double("geometry.wedge_angle_degrees", 30, Range::left_open(0, 90));
  c.opening = degrees * std::numbers::pi / 180;
  c.fill_volume_fraction = cfg.get_double("geometry.fill_volume_fraction", 0.6, Range::left_open(0.3, 0.74));
  c.wall_particle_diameter = cfg.get_double("geometry.wall_particle_diameter", d, Range::positive());
  {
    // Default: 30 degree tiles (the paper's wedge) where the wedge is a whole number of them, so
    // that 30, 60 and 90 degree wedges have the same wall layer (the band moves with its
    // texture: docs/split_bottom.md); otherwise one tile, the wedge itself.
    const double thirties = degrees / 30;
    const bool whole = std::abs(thirties - std::round(thirties)) < 1e-9 * thirties;
    const double tile = cfg.get_double("geometry.wall_tile_degrees", whole ? 30.0 : degrees, Range::left_open(0, degrees));
    const double tiles = degrees / tile;
    if (std::abs(tiles - std::round(tiles)) > 1e-9 * tiles)
      throw ConfigError("config key 'geometry.wall_tile_degrees' = " + num(tile) +
                        " must divide 'geometry.wedge_angle_degrees' = " + num(degrees) +
                        " a whole number of times (the wall rings repeat per tile)");
    c.wall_tile = tile * std::numbers::pi / 180;
  }
  {
    // Every particle must be farther than the interaction range from at least one periodic face,
    // or it would meet its own image (PeriodicCell::for_each_image refuses that at run time, on
    // whichever rank holds the particle). The innermost particles sit on the inner cylinder.
    const double r_max = 0.5 * std::max(c.common.particles.d_max(), c.wall_particle_diameter);
    const double range = 2 * r_max + c.common.skin, reach = c.inner_radius * std::sin(0.5 * c.opening);
    if (reach < range)
      throw ConfigError("config: the wedge is too narrow at the inner cylinder: 'geometry.inner_radius' = " +
                        num(c.inner_radius) + " times sin(wedge_angle_degrees / 2) = " + num(reach) +
                        " must be at least the interaction range 2 r_max + skin = " + num(range) +
                        "; raise the inner radius or the wedge angle, or use smaller particles");
  }
  if (count_given) {
    c.count = c.common.particles.count;
    c.fill_height = height_for_grains(c, c.count);
  } else {
    c.fill_height = cfg.get_double("geometry.fill_height", 0.04, Range::positive());
    c.count = grains_for_height(c, c.fill_height);
  }
  c.common.particles.count = c.count;
  cfg.record_derived("grain_count", static_cast<double>(c.count));
  cfg.record_derived("fill_height", c.fill_height);
  c.insertion_volume_fraction = cfg.get_double("fill.insertion_volume_fraction", 0.25, Range::left_open(0, 0.4));
  c.settle_kinetic_energy = cfg.get_double("fill.kinetic_energy_tolerance", 1e-6, Range::positive());
  c.settle_max_time = cfg.get_double("fill.max_time", 5.0, Range::positive());
  c.gravity = cfg.get_double("gravity.magnitude", 9.81, Range::non_negative());
  const double rps = cfg.get_double("drive.revolutions_per_second", 0.1, Range::closed(0, 10));
  c.omega = kTwoPi * rps;
  cfg.record_derived("omega_rad_per_s", c.omega);
  c.rotation_time = cfg.get_double("run.time", 10.0, Range::non_negative());
  c.measure_start = cfg.get_double("measure.start_time", 0.5 * c.rotation_time, Range::non_negative());
  if (c.measure_start > c.rotation_time)
    throw ConfigError("config key 'measure.start_time' = " + num(c.measure_start) + " exceeds 'run.time' = " +
                      num(c.rotation_time) + ": allowed [0, run.time]");
  c.sample_interval = cfg.get_double("measure.sample_interval", 0.01, Range::positive());
  c.series_interval = cfg.get_double("output.time_series_interval", 0.01, Range::positive());
  const double dr_default = 2.0 * d, span_r = c.outer_radius - c.inner_radius;
  c.bins_r = static_cast<int>(cfg.get_int("measure.bins_r", std::max<std::int64_t>(4, std::llround(span_r / dr_default)), 4, 10000));
  c.bins_z = static_cast<int>(cfg.get_int("measure.bins_z", std::max<std::int64_t>(2, std::llround(c.fill_height / dr_default)), 2, 10000));
  // w = d/2: a Gaussian of standard deviation w per axis widens an erf band of width W to
  // sqrt(W^2 + 2 w^2), less than a 2d bin's sqrt(W^2 + 2 (2d)^2 / 12).
  c.cg_width = cfg.get_double("measure.cg_width", 0.5 * d, Range::positive());
  c.band_rate_fraction = cfg.get_double("measure.band_rate_fraction", 0.5, Range::left_open(0, 1));
  c.output_file = cfg.get_string("output.file", "split_bottom.h5");
  c.quiet = cfg.get_bool("output.quiet", false);
  read_checkpointing(cfg, c.common);
  cfg.reject_unknown_keys();
  return c;
}

std::string describe(const SplitBottomConfig& c) {
  std::ostringstream o;
  o << describe(c.common);
  o << "split bottom: R_i = " << c.inner_radius << ", R_s = " << c.split_radius << ", R_o = " << c.outer_radius
    << " m, wedge " << c.opening * 180 / std::numbers::pi << " degrees, fill height H = " << c.fill_height
    << " m <-> N = " << c.count << " grains (at phi = " << c.fill_volume_fraction << ")\n";
  o << "  gravity " << c.gravity << " m/s^2, Omega = " << c.omega << " rad/s (" << c.omega / kTwoPi
    << " rev/s), rotation " << c.rotation_time << " s, averaging from " << c.measure_start << " s\n";
  return o.str();
}

}  // namespace rheodem
