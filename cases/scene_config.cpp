#include "cases/scene_config.hpp"

#include <cmath>
#include <numbers>
#include <sstream>

#include "contact/parameter_helpers.hpp"
#include "core/config_keys.hpp"
#include "core/particles.hpp"

namespace rheodem {

// The keys this file reads, with their defaults and ranges (core/config_keys.hpp).
const KeyTable& scene_keys() {
  using K = KeySpec;
  static const KeyTable t{
      "Every scene: scene, particles, contact law, time step, ranks, pair list",
      "both scenes (`simple_shear`, `split_bottom`)",
      {
          K::choice("scene.type", "simple_shear", {"simple_shear", "split_bottom"})
              .means("which scene the config describes (picks its reader and driver)"),
          K::integer("scene.seed", 1, 0).means("seed of the random insertion (same seed, same run)"),
          K::string("particles.start_file", "")
              .unit("path")
              .means("optional start configuration: `id x y z radius vx vy vz` rows (e.g. bench/data); "
                     "relative to the working directory"),
          K::integer("particles.count", 4096, 2, 1LL << 40)
              .means("number of particles N (split bottom: alternative to `geometry.fill_height`)"),
          K::number("particles.mean_diameter", 2.2, Range::positive()).unit("length").means("number-mean diameter d"),
          K::choice("particles.distribution", "uniform", {"uniform", "bidisperse"})
              .means("size distribution: uniform in [d_min, w d_min], or two sizes"),
          K::number("particles.polydispersity", 2.0, Range::closed(1.0, 10.0))
              .means("w = d_max / d_min of the uniform distribution"),
          K::number("particles.size_ratio", 2.0, Range::closed(1.0, 10.0))
              .means("bidisperse: d_large / d_small"),
          K::number("particles.large_volume_share", 0.5, Range::open(0.0, 1.0))
              .means("bidisperse: the large spheres' share of the solid volume"),
          K::number("particles.density", 2000, Range::positive()).unit("mass/length^3").means("particle density rho"),
          K::number("contact.stiffness", 1e8, Range::positive())
              .unit("force/length")
              .means("normal (loading) spring stiffness k"),
          K::choice("contact.damping", "constant", {"constant", "mass_scaled"})
              .means("normal dashpot: one gamma_n for all pairs, or gamma_n proportional to the pair's m_eff"),
          K::number("contact.restitution", 0.804, Range::left_open(0.0, 1.0))
              .means("restitution e of a mean pair; sets gamma_n (alternative to `contact.normal_viscosity`)"),
          K::number_without_default("contact.normal_viscosity", Range::non_negative(),
                                    "alternative to `contact.restitution`")
              .unit("mass/time (mass_scaled: 1/time)")
              .means("normal dashpot gamma_n given directly"),
          K::number_without_default("contact.listed_normal_viscosity", Range::non_negative(), "none")
              .unit("mass/time")
              .means("a literal table value of gamma_n, printed beside the derived one; not used"),
          K::number("contact.unloading_stiffness_ratio", 1.0, Range::at_least(1.0))
              .means("k2max / k of the hysteretic (Luding) law; 1 is the linear law"),
          K::number("contact.cohesion_stiffness_ratio", 0.0, Range::non_negative())
              .means("kc / k, adhesive branch of the hysteretic law (needs unloading ratio > 1)"),
          K::number("contact.plastic_depth", 0.05, Range::positive())
              .means("phi_f: plastic overlap depth of the hysteretic law, relative to the reduced diameter"),
          K::number("contact.tangential_stiffness_ratio", 0.286, Range::non_negative()).means("k_t / k"),
          K::number("contact.tangential_viscosity_ratio", 0.286, Range::non_negative()).means("gamma_t / gamma_n"),
          K::number("contact.friction", 0.01, Range::non_negative()).means("static sliding friction mu_s"),
          K::number("contact.dynamic_friction", 0, Range::non_negative())
              .derived("= `contact.friction`")
              .means("dynamic sliding friction mu_d (<= mu_s)"),
          K::number("contact.rolling_stiffness_ratio", 0.286, Range::non_negative()).means("k_r / k"),
          K::number("contact.rolling_viscosity_ratio", 0.286, Range::non_negative()).means("gamma_r / gamma_n"),
          K::number("contact.rolling_friction", 0.0, Range::non_negative())
              .means("rolling friction mu_r; 0 leaves the rolling part out of the kernel"),
          K::number("contact.torsion_stiffness_ratio", 0.286, Range::non_negative()).means("k_o / k"),
          K::number("contact.torsion_viscosity_ratio", 0.286, Range::non_negative()).means("gamma_o / gamma_n"),
          K::number("contact.torsion_friction", 0.0, Range::non_negative())
              .means("torsion friction mu_o; 0 leaves the torsion part out of the kernel"),
          K::number_without_default("time.dt", Range::positive(), "t_c/50 of the mean pair, or a binding limit")
              .unit("time")
              .means("time step (alternative to `time.dt_over_tc`)"),
          K::number_without_default("time.dt_over_tc", Range::left_open(0.0, 1.0),
                                    "0.02, or a binding limit")
              .means("time step as a fraction of the mean pair's contact time t_c"),
          K::boolean("time.allow_large_dt", false)
              .means("run although dt > t_c/10 of the smallest pair or > 0.2 m_eff/gamma_n"),
          K::boolean("time.velocity_predictor", true)
              .means("dashpots see a predicted v(t+dt) (second order); false: plain velocity Verlet"),
          K::integer("parallel.ranks_x", 0, 0, 1 << 20)
              .means("MPI ranks (or thread domains, parallel.threads) along x; 0: MPI_Dims_create chooses"),
          K::integer("parallel.ranks_y", 0, 0, 1 << 20).means("MPI ranks (or thread domains) along y; 0: automatic"),
          K::integer("parallel.ranks_z", 0, 0, 1 << 20).means("MPI ranks (or thread domains) along z; 0: automatic"),
          K::choice("parallel.threads", "auto", {"auto", "domains", "shared"})
              .means("how a rank's OMP_NUM_THREADS threads share the work. domains: each thread owns a sub-box "
                     "with its own arrays and works like a rank (the decomposition of as many ranks; needs "
                     "one MPI rank); shared: the threads split the loops over one set of arrays (bitwise the "
                     "one-thread trajectory for any thread count); auto: domains on one MPI rank, shared on several"),
          K::boolean("parallel.balance", true)
              .means("move the planes between ranks to equal particle counts at each rebuild"),
          K::choice("parallel.balance_by", "particles", {"particles", "time"})
              .means("what the balance equalises: the ranks' particle counts (the planes depend on the positions "
                     "alone), or their measured work time (a slower core or a denser region gets fewer particles; "
                     "runs on the same ranks then agree to round-off, not bitwise)"),
          K::boolean("parallel.shared_memory_halo", true)
              .means("halo messages through MPI-3 shared memory when all ranks share a node"),
          K::choice("parallel.kernel", "auto", {"auto", "scalar", "sse2", "avx2", "avx512"})
              .means("instruction set of the pair force kernel; auto: the widest this processor and build have "
                     "(bitwise the same forces; the pair search and the integrator use AVX-512 wherever the "
                     "processor has it, with the same results)"),
          K::number("neighbor.skin_over_diameter", 0.2, Range::left_open(0.0, 2.0))
              .means("Verlet skin / d: pair cut-off r_i + r_j + skin"),
      }};
  return t;
}

const KeyTable& simple_shear_keys() {
  using K = KeySpec;
  static const KeyTable t{
      "Simple shear: shear, stress control, preparation, run, steady state, output",
      "`scene.type = \"simple_shear\"` (also `rheodem cg`)",
      {
          K::choice("shear.mode", "stress_controlled", {"stress_controlled", "constant_volume"})
              .means("hold sigma_yy by letting L_y breathe, or keep the volume"),
          K::number("shear.p_star", 0.01, Range::positive())
              .means("p* = sigma_yy d / k, target stress (alternative to `shear.pressure`)"),
          K::number_without_default("shear.pressure", Range::positive(), "alternative to `shear.p_star`")
              .unit("force/length^2")
              .means("target sigma_yy given directly"),
          K::number("shear.inertial_number", 0.01, Range::left_open(0.0, 10.0))
              .means("I = gamma_dot d / sqrt(p / rho); sets the shear rate (alternative to `shear.shear_rate`)"),
          K::number_without_default("shear.shear_rate", Range::non_negative(), "alternative to `shear.inertial_number`")
              .unit("1/time")
              .means("shear rate gamma_dot given directly"),
          K::number("shear.volume_fraction", 0.0, Range::closed(0.0, 0.74))
              .means("constant_volume: the packing fraction (required there unless a start file is given)"),
          K::number("stress_control.gain", 0.2, Range::left_open(0.0, 10.0))
              .means("proportional gain of the box-length control"),
          K::number("stress_control.integral_gain", 0.0, Range::closed(0.0, 0.1)).means("integral gain"),
          K::number("stress_control.shear_rate_gain", 1.0, Range::closed(0.0, 10.0))
              .means("gain on the flow's own time scale 1/gamma_dot (collisional regime)"),
          K::number("stress_control.max_rate_over_shear_rate", 1.0, Range::positive())
              .means("limit on |L_y'/L_y| in units of gamma_dot"),
          K::number("preparation.insertion_volume_fraction", 0.3, Range::left_open(0.0, 0.45))
              .means("packing fraction of the random insertion before compression"),
          K::number("preparation.pressure_tolerance", 0.02, Range::left_open(0.0, 0.5))
              .means("isotropic compression ends when |p/p_target - 1| is below this"),
          K::number("run.strain", 5.0, Range::positive()).means("shear strain after preparation"),
          K::integer("run.steps", 0, 1)
              .no_default("alternative to `run.strain`")
              .means("shear steps after preparation"),
          K::number("steady.min_strain", 1.0, Range::non_negative())
              .means("earliest strain at which the steady window may start"),
          K::number("steady.window_strain", 2.0, Range::positive()).means("length of the averaging window in strain"),
          K::number("steady.tolerance", 0.02, Range::positive())
              .means("allowed relative drift of p, mu, phi over the window"),
          K::number_without_default("steady.target_error.mu", Range::open(0.0, 1.0), "none")
              .means("stop before run.strain once the relative standard error of mu is below this"),
          K::number_without_default("steady.target_error.phi", Range::open(0.0, 1.0), "none")
              .means("the same for phi (the run stops when every target given is met)"),
          K::number_without_default("steady.target_error.C", Range::open(0.0, 1.0), "none")
              .means("the same for C"),
          K::string("output.file", "rheodem_run.h5").unit("path").means("HDF5 run file (XDMF beside it); `-o` overrides"),
          K::number("output.time_series_strain", 0.01, Range::positive()).means("strain between time-series rows"),
          K::number("output.snapshot_strain", 1.0, Range::non_negative())
              .means("strain between particle snapshots; 0: none"),
          K::boolean("output.quiet", false).means("no progress lines"),
      }};
  return t;
}

const KeyTable& checkpoint_keys() {
  using K = KeySpec;
  static const KeyTable t{
      "Checkpoints and run-time checks",
      "both scenes",
      {
          K::integer("checkpoint.interval_steps", 0, 0).means("steps between checkpoints; 0: not by steps"),
          K::number("checkpoint.interval_minutes", 0.0, Range::non_negative())
              .unit("minutes (wall time)")
              .means("wall time between checkpoints; 0: not by time"),
          K::integer("checkpoint.keep", 3, 1, 1000).means("newest checkpoints kept beside the output"),
          K::boolean("checkpoint.on_signal", true)
              .means("SIGTERM/SIGINT/SIGUSR1: checkpoint and exit with code 3"),
          K::integer("checkpoint.signal_check_interval", 10, 1, 1000000)
              .means("steps between the ranks' collective signal checks"),
          K::integer("checkpoint.invariant_check_interval", 100, 1, 1000000000)
              .means("steps between checks for NaN, exploding velocities and lost particles"),
      }};
  return t;
}

namespace {

// parallel.kernel: "auto" (the widest this processor has) or one of the supported kernels.
KernelIsa read_kernel_isa(KeyReader& k) {
  const std::string name = k.choice("parallel.kernel");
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
  KeyReader k(cfg, scene_keys());
  ParticleInputs p;
  p.start_file = k.text("particles.start_file");
  p.count = k.integer("particles.count");
  p.mean_diameter = k.number("particles.mean_diameter");
  p.distribution = k.choice("particles.distribution");
  if (p.distribution == "uniform") {
    p.polydispersity = k.number("particles.polydispersity");
  } else {
    if (cfg.has("particles.polydispersity"))
      throw ConfigError("config key 'particles.polydispersity' applies to distribution = \"uniform\"; a bidisperse "
                        "mixture is set by 'particles.size_ratio' and 'particles.large_volume_share'");
    p.size_ratio = k.number("particles.size_ratio");
    p.large_volume_share = k.number("particles.large_volume_share");
    // n_l d_l^3 / (n_l d_l^3 + n_s d_s^3) = share  =>  n_l / n_s = share / (1 - share) / ratio^3
    const double per_small = p.large_volume_share / (1.0 - p.large_volume_share) / std::pow(p.size_ratio, 3);
    p.large_count = std::max<std::int64_t>(1, std::llround(double(p.count) * per_small / (1.0 + per_small)));
    cfg.record_derived("large_particle_count", double(p.large_count));
  }
  p.density = k.number("particles.density");
  return p;
}

// Table 1 inputs: k, e (or gamma_n), ratios, friction coefficients.
void read_contact(Config& cfg, SceneConfig& s) {
  KeyReader r(cfg, scene_keys());
  const ParticleInputs& pp = s.particles;
  ContactParams& c = s.contact;
  const double k = r.number("contact.stiffness");
  const std::string damping = r.choice("contact.damping");
  c.damping = damping == "constant" ? DampingMode::constant : DampingMode::mass_scaled;

  const double m_mean = sphere_mass(0.5 * pp.mean_diameter, pp.density);
  const double meff = 0.5 * m_mean;
  s.derived.mean_pair_mass = meff;
  double gamma_kg_s = 0;  // for the mean pair
  if (!cfg.has("contact.normal_viscosity") || cfg.has("contact.restitution")) {
    if (cfg.has("contact.normal_viscosity") && cfg.has("contact.restitution"))
      exactly_one(cfg, "contact.restitution", "contact.normal_viscosity");
    const double e = r.number("contact.restitution");
    gamma_kg_s = e == 1.0 ? 0.0 : dashpot_for_restitution(k, e, meff);
    c.normal.gamma = c.damping == DampingMode::constant ? gamma_kg_s : gamma_kg_s / meff;
  } else {
    c.normal.gamma = r.required_number("contact.normal_viscosity");
    gamma_kg_s = c.damping == DampingMode::constant ? c.normal.gamma : c.normal.gamma * meff;
  }
  if (cfg.has("contact.listed_normal_viscosity"))  // printed only; the physics uses the derived value
    s.derived.listed_normal_viscosity = r.required_number("contact.listed_normal_viscosity");
  c.normal.k1 = k;
  c.normal.k2max = k * r.number("contact.unloading_stiffness_ratio");
  c.normal.kc = k * r.number("contact.cohesion_stiffness_ratio");
  c.normal.phi_f = r.number("contact.plastic_depth");
  if (c.normal.kc > 0 && !c.normal.hysteretic())
    throw ConfigError("config key 'contact.cohesion_stiffness_ratio' = " + num(c.normal.kc / k) +
                      " needs the hysteretic law: set 'contact.unloading_stiffness_ratio' > 1");

  auto ratio = [&](const std::string& key) { return r.number(key); };
  c.tangential.k = k * ratio("contact.tangential_stiffness_ratio");
  c.tangential.gamma = c.normal.gamma * ratio("contact.tangential_viscosity_ratio");
  c.tangential.mu_s = r.number("contact.friction");
  c.tangential.mu_d = r.number("contact.dynamic_friction", c.tangential.mu_s);
  if (c.tangential.mu_d > c.tangential.mu_s)
    throw ConfigError("config key 'contact.dynamic_friction' = " + num(c.tangential.mu_d) +
                      " exceeds 'contact.friction' = " + num(c.tangential.mu_s) + ": allowed [0, friction]");
  if (c.tangential.mu_s > 0 && c.tangential.k == 0)
    throw ConfigError("config key 'contact.tangential_stiffness_ratio' = 0 with friction > 0: the tangential spring needs a stiffness");
  c.rolling.k = k * ratio("contact.rolling_stiffness_ratio");
  c.rolling.gamma = c.normal.gamma * ratio("contact.rolling_viscosity_ratio");
  c.rolling.mu = r.number("contact.rolling_friction");
  c.torsion.k = k * ratio("contact.torsion_stiffness_ratio");
  c.torsion.gamma = c.normal.gamma * ratio("contact.torsion_viscosity_ratio");
  c.torsion.mu = r.number("contact.torsion_friction");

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
  KeyReader k(cfg, scene_keys());
  const double tc = s.derived.contact_time_mean;
  const bool allow = k.flag("time.allow_large_dt");
  if (cfg.has("time.dt") && cfg.has("time.dt_over_tc")) exactly_one(cfg, "time.dt", "time.dt_over_tc");
  const double tmin = s.derived.contact_time_min;
  const double meff_min = 0.5 * sphere_mass(0.5 * s.particles.d_min(), s.particles.density);
  const double gmin = dashpot_coefficient(s.contact.normal.gamma, s.contact.damping, meff_min);
  const double dashpot_limit = gmin > 0 ? 0.2 * meff_min / gmin : INFINITY;  // explicit dashpot: dt << 2 m/gamma
  if (cfg.has("time.dt")) {
    s.dt = k.required_number("time.dt");
  } else if (cfg.has("time.dt_over_tc")) {
    s.dt = tc * k.required_number("time.dt_over_tc");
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
  s.velocity_predictor = k.flag("time.velocity_predictor");
  for (int d = 0; d < 3; ++d)
    s.ranks[d] = static_cast<int>(k.integer(std::string("parallel.ranks_") + "xyz"[d]));
  s.balance = k.flag("parallel.balance");
  s.balance_by_time = k.choice("parallel.balance_by") == "time";
  s.shared_memory_halo = k.flag("parallel.shared_memory_halo");
  s.threads = k.choice("parallel.threads");
  s.kernel = read_kernel_isa(k);
  s.skin = s.particles.mean_diameter * k.number("neighbor.skin_over_diameter");
}

// steady.target_error = {mu = 0.01, phi = 0.001, C = 0.005}: any non-empty subset of the three,
// each a relative standard error in (0, 1).
void read_target_error(KeyReader& r, SceneConfig& s) {
  if (!r.has("steady.target_error")) return;
  TargetError& t = s.steady_target;
  t.mu = r.optional_number("steady.target_error.mu").value_or(0);
  t.phi = r.optional_number("steady.target_error.phi").value_or(0);
  t.C = r.optional_number("steady.target_error.C").value_or(0);
  if (!t.any())
    throw ConfigError("config key 'steady.target_error' must be a table of relative errors with at least one of mu, phi, C, "
                      "each in (0, 1), e.g. {mu = 0.01, phi = 0.001, C = 0.005}");
}

void read_simple_shear(Config& cfg, SceneConfig& s) {
  KeyReader r(cfg, simple_shear_keys());
  const double d = s.particles.mean_diameter, rho = s.particles.density, k = s.contact.normal.k1;
  s.shear_mode = r.choice("shear.mode");
  if (cfg.has("shear.p_star") || !cfg.has("shear.pressure")) {
    if (cfg.has("shear.pressure")) exactly_one(cfg, "shear.p_star", "shear.pressure");
    s.p_star = r.number("shear.p_star");
    s.pressure = s.p_star * k / d;
  } else {
    s.pressure = r.required_number("shear.pressure");
    s.p_star = s.pressure * d / k;
  }
  const double pressure_rate = std::sqrt(s.pressure / rho) / d;  // 1 / pressure time scale
  if (cfg.has("shear.inertial_number") || !cfg.has("shear.shear_rate")) {
    if (cfg.has("shear.shear_rate")) exactly_one(cfg, "shear.inertial_number", "shear.shear_rate");
    s.inertial_number = r.number("shear.inertial_number");
    s.shear_rate = s.inertial_number * pressure_rate;
  } else {
    s.shear_rate = r.required_number("shear.shear_rate");
    s.inertial_number = s.shear_rate / pressure_rate;
  }
  s.volume_fraction = r.number("shear.volume_fraction");
  if (s.shear_mode == "constant_volume" && s.volume_fraction == 0 && s.particles.start_file.empty())
    throw ConfigError("config key 'shear.volume_fraction' is required for shear.mode = \"constant_volume\" (a value in (0, 0.74])");
  s.stress_control.target = s.pressure;
  s.stress_control.gain_p = r.number("stress_control.gain");
  s.stress_control.gain_i = r.number("stress_control.integral_gain");
  s.stress_control.gain_shear = r.number("stress_control.shear_rate_gain");
  s.stress_control.shear_rate = s.shear_rate;
  s.stress_control.max_rate = s.shear_rate * r.number("stress_control.max_rate_over_shear_rate");
  s.stress_control.stiffness = k;
  s.stress_control.diameter = d;
  s.stress_control.contact_time = s.derived.contact_time_mean;
  s.insertion_volume_fraction = r.number("preparation.insertion_volume_fraction");
  s.compression_tolerance = r.number("preparation.pressure_tolerance");
  if (cfg.has("run.steps")) {
    if (cfg.has("run.strain")) exactly_one(cfg, "run.strain", "run.steps");
    s.strain = static_cast<double>(r.integer("run.steps")) * s.shear_rate * s.dt;
  } else {
    s.strain = r.number("run.strain");
  }
  s.steady_min_strain = r.number("steady.min_strain");
  s.steady_window_strain = r.number("steady.window_strain");
  s.steady_tolerance = r.number("steady.tolerance");
  read_target_error(r, s);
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
  KeyReader r(cfg, simple_shear_keys());
  s.output_file = r.text("output.file");
  const double strain_unit = s.shear_rate > 0 ? 1.0 / (s.shear_rate * s.dt) : 1e4;  // steps per unit strain
  const double ts = r.number("output.time_series_strain");
  const double snap = r.number("output.snapshot_strain");
  s.time_series_interval = std::max<std::int64_t>(1, std::llround(ts * strain_unit));
  s.snapshot_interval = snap > 0 ? std::max<std::int64_t>(1, std::llround(snap * strain_unit)) : 0;
  s.quiet = r.flag("output.quiet");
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
  KeyReader k(cfg, scene_keys());
  SceneConfig s;
  s.type = k.choice("scene.type");
  s.seed = static_cast<std::uint64_t>(k.integer("scene.seed"));
  s.particles = read_particles(cfg);
  read_contact(cfg, s);
  read_time(cfg, s);
  return s;
}

void read_checkpointing(Config& cfg, SceneConfig& s) {
  KeyReader k(cfg, checkpoint_keys());
  CheckpointInputs& c = s.checkpoint;
  c.interval_steps = k.integer("checkpoint.interval_steps");
  c.interval_minutes = k.number("checkpoint.interval_minutes");
  c.keep = k.integer("checkpoint.keep");
  c.on_signal = k.flag("checkpoint.on_signal");
  c.signal_check_interval = k.integer("checkpoint.signal_check_interval");
  c.invariant_interval = k.integer("checkpoint.invariant_check_interval");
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
