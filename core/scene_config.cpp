#include "core/scene_config.hpp"

#include <cmath>
#include <numbers>
#include <sstream>

#include "contact/parameter_helpers.hpp"
#include "core/particles.hpp"

namespace rheodem {

namespace {

// parallel.kernel: "auto" (the widest this processor has) or one of the supported kernels.
KernelIsa read_kernel_isa(Config& cfg) {
  const std::string name = cfg.get_choice("parallel.kernel", "auto", {"auto", "scalar", "sse2", "avx2", "avx512"});
  if (name == "auto") return best_kernel_isa();
  const KernelIsa isa = *kernel_isa_from_name(name);
  std::string list = "\"auto\"";
  bool supported = false;
  for (KernelIsa s : supported_kernel_isas()) {
    list += std::string(", \"") + kernel_isa_name(s) + "\"";
    supported = supported || s == isa;
  }
  if (!supported)
    throw ConfigError("config key 'parallel.kernel' = \"" + name + "\" is not supported by this processor or build: choose one of " + list);
  return isa;
}


std::string num(double v) { return format_number(v, 6); }

// Exactly one of two alternative keys; returns which one was given (0 or 1).
int exactly_one(Config& cfg, const std::string& a, const std::string& b) {
  const bool ha = cfg.has(a), hb = cfg.has(b);
  if (ha && hb) throw ConfigError("config keys '" + a + "' and '" + b + "' contradict each other: give only one");
  if (!ha && !hb) throw ConfigError("config needs '" + a + "' or '" + b + "'");
  return ha ? 0 : 1;
}

ParticleInputs read_particles(Config& cfg) {
  ParticleInputs p;
  p.start_file = cfg.get_string("particles.start_file", "");
  p.count = cfg.get_int("particles.count", 4096, 2, 1LL << 40);
  p.mean_diameter = cfg.get_double("particles.mean_diameter", 2.2, Range::positive());
  p.distribution = cfg.get_choice("particles.distribution", "uniform", {"uniform", "bidisperse"});
  if (p.distribution == "uniform") {
    p.polydispersity = cfg.get_double("particles.polydispersity", 2.0, Range::closed(1.0, 10.0));
  } else {
    if (cfg.has("particles.polydispersity"))
      throw ConfigError("config key 'particles.polydispersity' applies to distribution = \"uniform\"; a bidisperse "
                        "mixture is set by 'particles.size_ratio' and 'particles.large_volume_share'");
    p.size_ratio = cfg.get_double("particles.size_ratio", 2.0, Range::closed(1.0, 10.0));
    p.large_volume_share = cfg.get_double("particles.large_volume_share", 0.5, Range::open(0.0, 1.0));
    // n_l d_l^3 / (n_l d_l^3 + n_s d_s^3) = share  =>  n_l / n_s = share / (1 - share) / ratio^3
    const double per_small = p.large_volume_share / (1.0 - p.large_volume_share) / std::pow(p.size_ratio, 3);
    p.large_count = std::max<std::int64_t>(1, std::llround(double(p.count) * per_small / (1.0 + per_small)));
    cfg.record_derived("large_particle_count", double(p.large_count));
  }
  p.density = cfg.get_double("particles.density", 2000, Range::positive());
  return p;
}

// Table 1 inputs: k, e (or gamma_n), ratios, friction coefficients.
void read_contact(Config& cfg, SceneConfig& s) {
  const ParticleInputs& pp = s.particles;
  ContactParams& c = s.contact;
  const double k = cfg.get_double("contact.stiffness", 1e8, Range::positive());
  const std::string damping = cfg.get_choice("contact.damping", "constant", {"constant", "mass_scaled"});
  c.damping = damping == "constant" ? DampingMode::constant : DampingMode::mass_scaled;

  const double m_mean = sphere_mass(0.5 * pp.mean_diameter, pp.density);
  const double meff = 0.5 * m_mean;
  s.derived.mean_pair_mass = meff;
  double gamma_kg_s = 0;  // for the mean pair
  if (!cfg.has("contact.normal_viscosity") || cfg.has("contact.restitution")) {
    if (cfg.has("contact.normal_viscosity") && cfg.has("contact.restitution"))
      exactly_one(cfg, "contact.restitution", "contact.normal_viscosity");
    const double e = cfg.get_double("contact.restitution", 0.804, Range::left_open(0.0, 1.0));
    gamma_kg_s = e == 1.0 ? 0.0 : dashpot_for_restitution(k, e, meff);
    c.normal.gamma = c.damping == DampingMode::constant ? gamma_kg_s : gamma_kg_s / meff;
  } else {
    c.normal.gamma = cfg.require_double("contact.normal_viscosity", Range::non_negative());
    gamma_kg_s = c.damping == DampingMode::constant ? c.normal.gamma : c.normal.gamma * meff;
  }
  if (cfg.has("contact.listed_normal_viscosity"))  // printed only; the physics uses the derived value
    s.derived.listed_normal_viscosity = cfg.require_double("contact.listed_normal_viscosity", Range::non_negative());
  c.normal.k1 = k;
  c.normal.k2max = k * cfg.get_double("contact.unloading_stiffness_ratio", 1.0, Range::at_least(1.0));
  c.normal.kc = k * cfg.get_double("contact.cohesion_stiffness_ratio", 0.0, Range::non_negative());
  c.normal.phi_f = cfg.get_double("contact.plastic_depth", 0.05, Range::positive());
  if (c.normal.kc > 0 && !c.normal.hysteretic())
    throw ConfigError("config key 'contact.cohesion_stiffness_ratio' = " + num(c.normal.kc / k) +
                      " needs the hysteretic law: set 'contact.unloading_stiffness_ratio' > 1");

  auto ratio = [&](const std::string& key) { return cfg.get_double(key, 0.286, Range::non_negative()); };
  c.tangential.k = k * ratio("contact.tangential_stiffness_ratio");
  c.tangential.gamma = c.normal.gamma * ratio("contact.tangential_viscosity_ratio");
  c.tangential.mu_s = cfg.get_double("contact.friction", 0.01, Range::non_negative());
  c.tangential.mu_d = cfg.get_double("contact.dynamic_friction", c.tangential.mu_s, Range::non_negative());
  if (c.tangential.mu_d > c.tangential.mu_s)
    throw ConfigError("config key 'contact.dynamic_friction' = " + num(c.tangential.mu_d) +
                      " exceeds 'contact.friction' = " + num(c.tangential.mu_s) + ": allowed [0, friction]");
  if (c.tangential.mu_s > 0 && c.tangential.k == 0)
    throw ConfigError("config key 'contact.tangential_stiffness_ratio' = 0 with friction > 0: the tangential spring needs a stiffness");
  c.rolling.k = k * ratio("contact.rolling_stiffness_ratio");
  c.rolling.gamma = c.normal.gamma * ratio("contact.rolling_viscosity_ratio");
  c.rolling.mu = cfg.get_double("contact.rolling_friction", 0.0, Range::non_negative());
  c.torsion.k = k * ratio("contact.torsion_stiffness_ratio");
  c.torsion.gamma = c.normal.gamma * ratio("contact.torsion_viscosity_ratio");
  c.torsion.mu = cfg.get_double("contact.torsion_friction", 0.0, Range::non_negative());

  s.derived.normal_dashpot_mean = gamma_kg_s;
  s.derived.contact_time_mean = contact_duration(k, gamma_kg_s, meff);
  s.derived.restitution_mean = restitution(k, gamma_kg_s, meff);
  const double m_min = 0.5 * sphere_mass(0.5 * pp.d_min(), pp.density);
  s.derived.contact_time_min = std::numbers::pi * std::sqrt(m_min / k);
  if (!std::isfinite(s.derived.contact_time_mean))
    throw ConfigError("config: the normal dashpot overdamps the mean pair (no rebound): raise 'contact.restitution'");
  cfg.record_derived("normal_dashpot_mean_pair_kg_per_s", gamma_kg_s);
  cfg.record_derived("contact_time_mean_pair", s.derived.contact_time_mean);
  cfg.record_derived("contact_time_smallest_pair_undamped", s.derived.contact_time_min);
  cfg.record_derived("restitution_mean_pair", s.derived.restitution_mean);
}

void read_time(Config& cfg, SceneConfig& s) {
  const double tc = s.derived.contact_time_mean;
  const bool allow = cfg.get_bool("time.allow_large_dt", false);
  if (cfg.has("time.dt") && cfg.has("time.dt_over_tc")) exactly_one(cfg, "time.dt", "time.dt_over_tc");
  const double tmin = s.derived.contact_time_min;
  const double meff_min = 0.5 * sphere_mass(0.5 * s.particles.d_min(), s.particles.density);
  const double gmin = dashpot_coefficient(s.contact.normal.gamma, s.contact.damping, meff_min);
  const double dashpot_limit = gmin > 0 ? 0.2 * meff_min / gmin : INFINITY;  // explicit dashpot: dt << 2 m/gamma
  if (cfg.has("time.dt")) {
    s.dt = cfg.require_double("time.dt", Range::positive());
  } else if (cfg.has("time.dt_over_tc")) {
    s.dt = tc * cfg.require_double("time.dt_over_tc", Range::left_open(0.0, 1.0));
  } else {
    // Default: t_c/50 of the mean pair, unless a limit below binds (a nearly overdamped dashpot,
    // e -> 0, or a very small smallest particle): then the limit itself.
    s.dt = std::min({0.02 * tc, tmin / 10, dashpot_limit});
  }
  if ((s.dt > tmin / 10 || s.dt > dashpot_limit) && !allow)
    throw ConfigError("time step dt = " + num(s.dt) + " is too large: it must be <= t_c/10 = " + num(tmin / 10) +
                      " (undamped contact time of the smallest pair) and <= 0.2 m_eff/gamma_n = " +
                      num(dashpot_limit) + "; lower 'time.dt_over_tc', or set 'time.allow_large_dt' = true to override");
  cfg.record_derived("dt", s.dt);
  cfg.record_derived("dt_over_tc_mean_pair", s.dt / tc);
  cfg.record_derived("dt_over_tc_smallest_pair", s.dt / tmin);
  s.velocity_predictor = cfg.get_bool("time.velocity_predictor", true);
  for (int d = 0; d < 3; ++d)
    s.ranks[d] = static_cast<int>(cfg.get_int(std::string("parallel.ranks_") + "xyz"[d], 0, 0, 1 << 20));
  s.balance = cfg.get_bool("parallel.balance", true);
  s.shared_memory_halo = cfg.get_bool("parallel.shared_memory_halo", true);
  s.kernel = read_kernel_isa(cfg);
  s.skin = s.particles.mean_diameter * cfg.get_double("neighbor.skin_over_diameter", 0.2, Range::left_open(0.0, 2.0));
}

// steady.target_error = {mu = 0.01, phi = 0.001, C = 0.005}: any non-empty subset of the three,
// each a relative standard error in (0, 1).
void read_target_error(Config& cfg, SceneConfig& s) {
  if (!cfg.has("steady.target_error")) return;
  const Range relative = Range::open(0.0, 1.0);
  TargetError& t = s.steady_target;
  t.mu = cfg.optional_double("steady.target_error.mu", relative).value_or(0);
  t.phi = cfg.optional_double("steady.target_error.phi", relative).value_or(0);
  t.C = cfg.optional_double("steady.target_error.C", relative).value_or(0);
  if (!t.any())
    throw ConfigError("config key 'steady.target_error' must be a table of relative errors with at least one of mu, phi, C, "
                      "each in (0, 1), e.g. {mu = 0.01, phi = 0.001, C = 0.005}");
}

void read_simple_shear(Config& cfg, SceneConfig& s) {
  const double d = s.particles.mean_diameter, rho = s.particles.density, k = s.contact.normal.k1;
  s.shear_mode = cfg.get_choice("shear.mode", "stress_controlled", {"stress_controlled", "constant_volume"});
  if (cfg.has("shear.p_star") || !cfg.has("shear.pressure")) {
    if (cfg.has("shear.pressure")) exactly_one(cfg, "shear.p_star", "shear.pressure");
    s.p_star = cfg.get_double("shear.p_star", 0.01, Range::positive());
    s.pressure = s.p_star * k / d;
  } else {
    s.pressure = cfg.require_double("shear.pressure", Range::positive());
    s.p_star = s.pressure * d / k;
  }
  const double pressure_rate = std::sqrt(s.pressure / rho) / d;  // 1 / pressure time scale
  if (cfg.has("shear.inertial_number") || !cfg.has("shear.shear_rate")) {
    if (cfg.has("shear.shear_rate")) exactly_one(cfg, "shear.inertial_number", "shear.shear_rate");
    s.inertial_number = cfg.get_double("shear.inertial_number", 0.01, Range::left_open(0.0, 10.0));
    s.shear_rate = s.inertial_number * pressure_rate;
  } else {
    s.shear_rate = cfg.require_double("shear.shear_rate", Range::non_negative());
    s.inertial_number = s.shear_rate / pressure_rate;
  }
  s.volume_fraction = cfg.get_double("shear.volume_fraction", 0.0, Range::closed(0.0, 0.74));
  if (s.shear_mode == "constant_volume" && s.volume_fraction == 0 && s.particles.start_file.empty())
    throw ConfigError("config key 'shear.volume_fraction' is required for shear.mode = \"constant_volume\" (a value in (0, 0.74])");
  s.stress_control.target = s.pressure;
  s.stress_control.gain_p = cfg.get_double("stress_control.gain", 0.2, Range::left_open(0.0, 10.0));
  s.stress_control.gain_i = cfg.get_double("stress_control.integral_gain", 0.0, Range::closed(0.0, 0.1));
  s.stress_control.gain_shear = cfg.get_double("stress_control.shear_rate_gain", 1.0, Range::closed(0.0, 10.0));
  s.stress_control.shear_rate = s.shear_rate;
  s.stress_control.max_rate = s.shear_rate * cfg.get_double("stress_control.max_rate_over_shear_rate", 1.0, Range::positive());
  s.stress_control.stiffness = k;
  s.stress_control.diameter = d;
  s.stress_control.contact_time = s.derived.contact_time_mean;
  s.insertion_volume_fraction = cfg.get_double("preparation.insertion_volume_fraction", 0.3, Range::left_open(0.0, 0.45));
  s.compression_tolerance = cfg.get_double("preparation.pressure_tolerance", 0.02, Range::left_open(0.0, 0.5));
  if (cfg.has("run.steps")) {
    if (cfg.has("run.strain")) exactly_one(cfg, "run.strain", "run.steps");
    s.strain = static_cast<double>(cfg.get_int("run.steps", 0, 1)) * s.shear_rate * s.dt;
  } else {
    s.strain = cfg.get_double("run.strain", 5.0, Range::positive());
  }
  s.steady_min_strain = cfg.get_double("steady.min_strain", 1.0, Range::non_negative());
  s.steady_window_strain = cfg.get_double("steady.window_strain", 2.0, Range::positive());
  s.steady_tolerance = cfg.get_double("steady.tolerance", 0.02, Range::positive());
  read_target_error(cfg, s);
  // (with a round-off margin: 0.1 + 0.2 must fit in a run of 0.3)
  if (s.steady_min_strain + s.steady_window_strain > s.strain * (1 + 1e-9))
    throw ConfigError("config: 'steady.min_strain' + 'steady.window_strain' = " +
                      num(s.steady_min_strain + s.steady_window_strain) + " exceeds 'run.strain' = " + num(s.strain) +
                      ": the run would end before a steady window could be averaged");
  // The fitted forms are first-order expansions valid for I < 0.5 and p* < 0.1 (docs/science.md).
  if (s.p_star > 0.1)
    s.warnings.push_back("p* = " + num(s.p_star) + " is above 0.1, outside the validity of the rheology model " +
                         "(overlaps exceed ~10% of a diameter): results are not comparable with the fits");
  if (s.inertial_number >= 0.5)
    s.warnings.push_back("I = " + num(s.inertial_number) + " is at or above 0.5, outside the validity of the " +
                         "rheology model (dilute, collisional flow)");
  cfg.record_derived("pressure", s.pressure);
  cfg.record_derived("p_star", s.p_star);
  cfg.record_derived("shear_rate", s.shear_rate);
  cfg.record_derived("inertial_number", s.inertial_number);
}

void read_output(Config& cfg, SceneConfig& s) {
  s.output_file = cfg.get_string("output.file", "rheodem_run.h5");
  const double strain_unit = s.shear_rate > 0 ? 1.0 / (s.shear_rate * s.dt) : 1e4;  // steps per unit strain
  const double ts = cfg.get_double("output.time_series_strain", 0.01, Range::positive());
  const double snap = cfg.get_double("output.snapshot_strain", 1.0, Range::non_negative());
  s.time_series_interval = std::max<std::int64_t>(1, std::llround(ts * strain_unit));
  s.snapshot_interval = snap > 0 ? std::max<std::int64_t>(1, std::llround(snap * strain_unit)) : 0;
  s.quiet = cfg.get_bool("output.quiet", false);
}

// The sheared box is about the packing's volume at random close packing (phi ~ 0.64). It must
// hold twice the interaction range (halo width d_max + skin) along each axis, and each rank's
// sub-box at least one halo width; checked here so that a run that cannot work is rejected
// before any output is written.
void check_box_fits(const SceneConfig& s) {
  if (s.type != "simple_shear" || !s.particles.start_file.empty()) return;  // periodic cuboid scenes only
  const double a = s.particles.d_min(), b = s.particles.d_max();
  const double mean_d3 = b > a ? (b * b * b * b - a * a * a * a) / (4 * (b - a)) : a * a * a;
  const double L = std::cbrt(s.particles.count * std::numbers::pi / 6 * mean_d3 / 0.64);
  const double halo = b + s.skin;
  if (L < 2 * halo)
    throw ConfigError("config key 'particles.count' = " + std::to_string(s.particles.count) +
                      " is too small: the box (about " + num(L) + " wide) must be at least twice the interaction range (" +
                      num(2 * halo) + " = 2 (d_max + skin)); use at least " +
                      std::to_string(static_cast<long>(std::ceil(s.particles.count * std::pow(2 * halo / L, 3)))) +
                      " particles");
  for (int d = 0; d < 3; ++d)
    if (s.ranks[d] > 0 && L / s.ranks[d] < halo)
      throw ConfigError(std::string("config key 'parallel.ranks_") + "xyz"[d] + "' = " + std::to_string(s.ranks[d]) +
                        " is too many: each rank's sub-box (about " + num(L / s.ranks[d]) +
                        " wide) must be at least the interaction range " + num(halo) + "; allowed at most " +
                        std::to_string(static_cast<int>(L / halo)));
}


}  // namespace

SceneConfig read_scene_inputs(Config& cfg) {
  SceneConfig s;
  s.type = cfg.get_choice("scene.type", "simple_shear", {"simple_shear", "split_bottom"});
  s.seed = static_cast<std::uint64_t>(cfg.get_int("scene.seed", 1, 0));
  s.particles = read_particles(cfg);
  read_contact(cfg, s);
  read_time(cfg, s);
  return s;
}

void read_checkpointing(Config& cfg, SceneConfig& s) {
  CheckpointInputs& c = s.checkpoint;
  c.interval_steps = cfg.get_int("checkpoint.interval_steps", 0, 0);
  c.interval_minutes = cfg.get_double("checkpoint.interval_minutes", 0.0, Range::non_negative());
  c.keep = cfg.get_int("checkpoint.keep", 3, 1, 1000);
  c.on_signal = cfg.get_bool("checkpoint.on_signal", true);
  c.signal_check_interval = cfg.get_int("checkpoint.signal_check_interval", 10, 1, 1000000);
  c.invariant_interval = cfg.get_int("checkpoint.invariant_check_interval", 100, 1, 1000000000);
}

SceneConfig read_scene_config(Config& cfg) {
  SceneConfig s = read_scene_inputs(cfg);
  if (s.type != "simple_shear")
    throw ConfigError("scene.type = \"" + s.type + "\" is read by its own scene reader (cases/" + s.type + ")");
  read_simple_shear(cfg, s);
  read_output(cfg, s);
  read_checkpointing(cfg, s);
  s.cg = cg::read_definitions(cfg, s.particles.mean_diameter, s.particles.density, s.contact.normal.k1, "strain",
                              s.shear_rate > 0 ? 1.0 / (s.shear_rate * s.dt) : 1e4);
  cfg.reject_unknown_keys();
  check_box_fits(s);
  return s;
}

std::string describe(const SceneConfig& s) {
  std::ostringstream o;
  const ContactParams& c = s.contact;
  o << "scene " << s.type << ": N = " << s.particles.count << ", d = " << s.particles.mean_diameter
    << ", w = " << s.particles.polydispersity << ", rho = " << s.particles.density << "\n";
  if (s.particles.distribution == "bidisperse")
    o << "  bidisperse: " << s.particles.large_count << " of d = " << s.particles.d_max() << ", "
      << s.particles.count - s.particles.large_count << " of d = " << s.particles.d_min() << "\n";
  o << "contact: k = " << c.normal.k1 << (c.normal.hysteretic() ? " (hysteretic, k2max = " + num(c.normal.k2max) + ")" : " (linear)")
    << ", derived gamma_n = " << s.derived.normal_dashpot_mean << " kg/s for the mean pair"
    << " (" << (c.damping == DampingMode::constant ? "constant" : "mass-scaled") << " damping)";
  if (s.derived.listed_normal_viscosity >= 0)
    o << "; listed (literal) gamma_n = " << s.derived.listed_normal_viscosity << ", not used";
  o << "\n";
  o << "  t_c(mean pair) = " << s.derived.contact_time_mean << ", t_c(smallest pair, undamped) = "
    << s.derived.contact_time_min << ", implied restitution e = " << s.derived.restitution_mean << "\n";
  o << "  tangential k_t = " << c.tangential.k << ", mu = " << c.tangential.mu_s
    << (c.tangential.active() ? "" : " (off)") << "; rolling " << (c.rolling.active() ? "on" : "off")
    << "; torsion " << (c.torsion.active() ? "on" : "off") << "\n";
  o << "pair kernel: " << pair_kernel_description(c, s.kernel) << "\n";
  o << "time step dt = " << s.dt << " (dt/t_c = " << s.dt / s.derived.contact_time_mean << " mean pair, "
    << s.dt / s.derived.contact_time_min << " smallest pair)\n";
  if (s.type == "simple_shear")
    o << "shear: " << s.shear_mode << ", gamma_dot = " << s.shear_rate << ", I = " << s.inertial_number
      << ", p = " << s.pressure << ", p* = " << s.p_star << ", strain " << s.strain
      << (s.steady_target.any() ? " (at most: stops once the target errors are met)" : "") << "\n";
  if (s.type == "simple_shear" && s.steady_target.any())
    o << "steady: average from strain " << s.steady_min_strain << " (window at least " << s.steady_window_strain
      << "), relative error targets mu " << s.steady_target.mu << ", phi " << s.steady_target.phi << ", C "
      << s.steady_target.C << " (0: none)\n";
  for (const auto& w : s.warnings) o << "WARNING: " << w << "\n";
  return o.str();
}

}  // namespace rheodem
