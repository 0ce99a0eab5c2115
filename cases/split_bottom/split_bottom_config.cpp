#include <cmath>
#include <numbers>
#include <sstream>

#include "cases/split_bottom/split_bottom.hpp"
#include "core/config_keys.hpp"

namespace rheodem {

namespace {
std::string num(double v) { return format_number(v, 6); }
constexpr double kTwoPi = 2.0 * std::numbers::pi;
}  // namespace

const KeyTable& split_bottom_keys() {
  using K = KeySpec;
  static const KeyTable t{
      "Split bottom: geometry, filling, gravity, drive, run, measurement, output",
      "`scene.type = \"split_bottom\"` (SI units)",
      {
          K::number("geometry.inner_radius", 0.0147, Range::positive()).unit("m").means("R_i, fixed inner cylinder"),
          K::number("geometry.outer_radius", 0.110, Range::positive()).unit("m").means("R_o, rotating outer cylinder"),
          K::number("geometry.split_radius", 0.085, Range::positive())
              .unit("m")
              .means("R_s: the bottom is fixed inside, rotates outside (R_i < R_s < R_o)"),
          K::number("geometry.wedge_angle_degrees", 30, Range::left_open(0, 90))
              .unit("degrees")
              .means("opening of the simulated wedge (rotational periodic faces)"),
          K::number("geometry.fill_volume_fraction", 0.6, Range::left_open(0.3, 0.74))
              .means("packing fraction that turns the fill height into a grain count and back"),
          K::number("geometry.fill_height", 0.04, Range::positive())
              .unit("m")
              .means("target fill height H (alternative to `particles.count`)"),
          K::number("geometry.wall_particle_diameter", 0, Range::positive())
              .derived("= `particles.mean_diameter`")
              .unit("m")
              .means("diameter of the rough walls' particles"),
          K::number("geometry.wall_tile_degrees", 0, Range{})
              .derived("30 where it divides the wedge, else the wedge angle")
              .derived_range_of("(0, wedge_angle_degrees], dividing it")
              .unit("degrees")
              .means("the rough wall rings repeat per tile of this angle"),
          K::number("fill.insertion_volume_fraction", 0.25, Range::left_open(0, 0.4))
              .means("packing fraction of the random insertion"),
          K::number("fill.kinetic_energy_tolerance", 1e-6, Range::positive())
              .means("settled when the kinetic energy per grain < this m g d"),
          K::number("fill.max_time", 5.0, Range::positive()).unit("s").means("longest settling time"),
          K::number("gravity.magnitude", 9.81, Range::non_negative()).unit("m/s^2").means("gravity along -z"),
          K::number("drive.revolutions_per_second", 0.1, Range::closed(0, 10))
              .unit("1/s")
              .means("rotation rate Omega / 2 pi of the outer cylinder and ring"),
          K::number("run.time", 10.0, Range::non_negative()).unit("s").means("rotation time after filling"),
          K::number("measure.start_time", 0, Range::non_negative())
              .derived("= `run.time` / 2")
              .unit("s")
              .means("start of the averaging window (after the rotation starts; <= run.time)"),
          K::number("measure.sample_interval", 0.01, Range::positive()).unit("s").means("time between field samples"),
          K::integer("measure.bins_r", 0, 4, 10000)
              .derived("(R_o - R_i) / 2d, at least 4")
              .means("radial nodes of the (r, z) grid"),
          K::integer("measure.bins_z", 0, 2, 10000)
              .derived("H / 2d, at least 2")
              .means("vertical nodes of the (r, z) grid"),
          K::number("measure.cg_width", 0, Range::positive())
              .derived("= `particles.mean_diameter` / 2")
              .unit("m")
              .means("Gaussian coarse-graining width w of the (r, z) fields"),
          K::number("measure.band_rate_fraction", 0.5, Range::left_open(0, 1))
              .means("band centre: where the strain rate exceeds this fraction of its maximum at that height"),
          K::number("output.time_series_interval", 0.01, Range::positive()).unit("s").means("time between time-series rows"),
          K::string("output.file", "split_bottom.h5").unit("path").means("HDF5 run file; `-o` overrides"),
          K::boolean("output.quiet", false).means("no progress lines"),
      }};
  return t;
}

SplitBottomConfig read_split_bottom_config(Config& cfg) {
  SplitBottomConfig c;
  const bool count_given = cfg.has("particles.count");
  const bool height_given = cfg.has("geometry.fill_height");
  if (count_given && height_given)
    throw ConfigError("config keys 'particles.count' and 'geometry.fill_height' contradict each other: give only one "
                      "(N follows from H and H from N)");
  c.common = read_scene_inputs(cfg);
  KeyReader k(cfg, split_bottom_keys());
  if (c.common.type != "split_bottom")
    throw ConfigError("scene.type = \"" + c.common.type + "\": the split-bottom reader needs \"split_bottom\"");
  const double d = c.common.particles.mean_diameter;
  c.inner_radius = k.number("geometry.inner_radius");
  c.outer_radius = k.number("geometry.outer_radius");
  c.split_radius = k.number("geometry.split_radius");
  if (!(c.inner_radius < c.split_radius && c.split_radius < c.outer_radius))
    throw ConfigError("config: geometry needs inner_radius < split_radius < outer_radius (got " + num(c.inner_radius) +
                      ", " + num(c.split_radius) + ", " + num(c.outer_radius) + ")");
  const double degrees = k.number("geometry.wedge_angle_degrees");
  c.opening = degrees * std::numbers::pi / 180;
  c.fill_volume_fraction = k.number("geometry.fill_volume_fraction");
  c.wall_particle_diameter = k.number("geometry.wall_particle_diameter", d);
  {
    // Default: 30 degree tiles (the paper's wedge) where the wedge is a whole number of them, so
    // that 30, 60 and 90 degree wedges have the same wall layer (the band moves with its
    // texture: docs/split_bottom.md); otherwise one tile, the wedge itself.
    const double thirties = degrees / 30;
    const bool whole = std::abs(thirties - std::round(thirties)) < 1e-9 * thirties;
    const double tile = k.number("geometry.wall_tile_degrees", whole ? 30.0 : degrees, Range::left_open(0, degrees));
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
    c.fill_height = k.number("geometry.fill_height");
    c.count = grains_for_height(c, c.fill_height);
  }
  c.common.particles.count = c.count;
  cfg.record_derived("grain_count", static_cast<double>(c.count));
  cfg.record_derived("fill_height", c.fill_height);
  c.insertion_volume_fraction = k.number("fill.insertion_volume_fraction");
  c.settle_kinetic_energy = k.number("fill.kinetic_energy_tolerance");
  c.settle_max_time = k.number("fill.max_time");
  c.gravity = k.number("gravity.magnitude");
  const double rps = k.number("drive.revolutions_per_second");
  c.omega = kTwoPi * rps;
  cfg.record_derived("omega_rad_per_s", c.omega);
  c.rotation_time = k.number("run.time");
  c.measure_start = k.number("measure.start_time", 0.5 * c.rotation_time);
  if (c.measure_start > c.rotation_time)
    throw ConfigError("config key 'measure.start_time' = " + num(c.measure_start) + " exceeds 'run.time' = " +
                      num(c.rotation_time) + ": allowed [0, run.time]");
  c.sample_interval = k.number("measure.sample_interval");
  c.series_interval = k.number("output.time_series_interval");
  const double dr_default = 2.0 * d, span_r = c.outer_radius - c.inner_radius;
  c.bins_r = static_cast<int>(k.integer("measure.bins_r", std::max<std::int64_t>(4, std::llround(span_r / dr_default))));
  c.bins_z = static_cast<int>(k.integer("measure.bins_z", std::max<std::int64_t>(2, std::llround(c.fill_height / dr_default))));
  // w = d/2: a Gaussian of standard deviation w per axis widens an erf band of width W to
  // sqrt(W^2 + 2 w^2), less than a 2d bin's sqrt(W^2 + 2 (2d)^2 / 12).
  c.cg_width = k.number("measure.cg_width", 0.5 * d);
  c.band_rate_fraction = k.number("measure.band_rate_fraction");
  c.output_file = k.text("output.file");
  c.quiet = k.flag("output.quiet");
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
