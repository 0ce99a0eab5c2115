// Bad input must give a clear error that names the key, the value and what is allowed, and
// a run with a bad config must exit non-zero without touching an earlier output file.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "core/config.hpp"
#include "core/scene_config.hpp"

using namespace rheodem;

namespace {

// A small valid scene; each case below breaks one thing.
const char* kValid = R"(
[scene]
type = "simple_shear"
[particles]
count = 64
[contact]
stiffness = 1e8
restitution = 0.804
[shear]
p_star = 0.01
inertial_number = 0.01
[run]
strain = 4.0
)";

std::string error_of(const std::string& text, const std::vector<std::string>& sets = {}) {
  try {
    Config cfg = Config::from_string(text, sets, "test.toml");
    read_scene_config(cfg);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

struct BadCase {
  std::string name;
  std::vector<std::string> sets;  // applied to kValid
  std::vector<std::string> must_mention;
};

}  // namespace

TEST(Config, ValidSceneResolvesWithDefaultsAndDerivedValues) {
  Config cfg = Config::from_string(kValid, {}, "test.toml");
  const SceneConfig s = read_scene_config(cfg);
  EXPECT_EQ(s.particles.count, 64);
  EXPECT_NEAR(s.derived.restitution_mean, 0.804, 1e-12);
  EXPECT_NEAR(s.dt / s.derived.contact_time_mean, 0.02, 1e-12);
  const std::string resolved = cfg.resolved_toml();
  for (const char* key : {"polydispersity", "tangential_stiffness_ratio", "dt_over_tc", "contact_time_mean_pair",
                          "inertial_number", "time_series_strain"})
    EXPECT_NE(resolved.find(key), std::string::npos) << key << " missing from resolved config:\n" << resolved;
}

TEST(Config, OverridesApplyAndAreTyped) {
  Config cfg = Config::from_string(kValid, {"contact.restitution=0.5", "particles.count=128"}, "test.toml");
  const SceneConfig s = read_scene_config(cfg);
  EXPECT_NEAR(s.derived.restitution_mean, 0.5, 1e-12);
  EXPECT_EQ(s.particles.count, 128);
}

TEST(Config, EveryBadInputNamesKeyValueAndAllowed) {
  const std::vector<BadCase> cases = {
      {"unknown key", {"contact.stifness=1e8"}, {"contact.stifness", "unknown"}},
      {"unknown section", {"bogus.value=1"}, {"bogus.value"}},
      {"wrong type string", {"contact.stiffness=\"stiff\""}, {"contact.stiffness", "stiff", "number"}},
      {"wrong type bool", {"particles.count=true"}, {"particles.count", "whole number"}},
      {"fractional count", {"particles.count=10.5"}, {"particles.count", "10.5"}},
      {"zero stiffness", {"contact.stiffness=0"}, {"contact.stiffness", "0", "(0, inf)"}},
      {"negative stiffness", {"contact.stiffness=-5"}, {"contact.stiffness", "-5"}},
      {"restitution > 1", {"contact.restitution=1.5"}, {"contact.restitution", "1.5", "(0, 1]"}},
      {"restitution 0", {"contact.restitution=0"}, {"contact.restitution", "(0, 1]"}},
      {"negative friction", {"contact.friction=-0.1"}, {"contact.friction", "-0.1"}},
      {"dynamic > static friction", {"contact.dynamic_friction=0.5"}, {"contact.dynamic_friction", "0.5"}},
      {"polydispersity < 1", {"particles.polydispersity=0.5"}, {"particles.polydispersity", "0.5", "[1, 10]"}},
      {"negative density", {"particles.density=-1"}, {"particles.density"}},
      {"too few particles", {"particles.count=1"}, {"particles.count", "1"}},
      {"dt too large", {"time.dt_over_tc=0.5"}, {"dt", "too large", "allow_large_dt"}},
      {"dt and dt_over_tc", {"time.dt=1e-5", "time.dt_over_tc=0.01"}, {"time.dt", "time.dt_over_tc", "only one"}},
      {"restitution and viscosity", {"contact.normal_viscosity=1"}, {"contact.restitution", "contact.normal_viscosity"}},
      {"p_star and pressure", {"shear.pressure=1e5"}, {"shear.p_star", "shear.pressure"}},
      {"I and shear rate", {"shear.shear_rate=0.1"}, {"shear.inertial_number", "shear.shear_rate"}},
      {"negative p_star", {"shear.p_star=-0.01"}, {"shear.p_star", "-0.01"}},
      {"zero inertial number", {"shear.inertial_number=0"}, {"shear.inertial_number"}},
      {"bad shear mode", {"shear.mode=\"sideways\""}, {"shear.mode", "sideways", "stress_controlled", "constant_volume"}},
      {"bad scene type", {"scene.type=\"volcano\""}, {"scene.type", "volcano", "simple_shear"}},
      {"bad damping", {"contact.damping=\"sticky\""}, {"contact.damping", "sticky", "mass_scaled"}},
      {"constant volume without phi", {"shear.mode=\"constant_volume\""}, {"shear.volume_fraction", "constant_volume"}},
      {"phi above close packing", {"shear.volume_fraction=0.9"}, {"shear.volume_fraction", "0.9"}},
      {"unloading stiffness < 1", {"contact.unloading_stiffness_ratio=0.5"}, {"contact.unloading_stiffness_ratio"}},
      {"cohesion without hysteresis", {"contact.cohesion_stiffness_ratio=0.2"}, {"contact.cohesion_stiffness_ratio", "hysteretic"}},
      {"friction without spring", {"contact.tangential_stiffness_ratio=0"}, {"contact.tangential_stiffness_ratio"}},
      {"window longer than run", {"steady.window_strain=10"}, {"steady.window_strain", "run.strain"}},
      {"stress gain too large", {"stress_control.gain=50"}, {"stress_control.gain", "50"}},
      {"skin too large", {"neighbor.skin_over_diameter=3"}, {"neighbor.skin_over_diameter"}},
      {"negative strain", {"run.strain=-1"}, {"run.strain"}},
      {"insertion too dense", {"preparation.insertion_volume_fraction=0.6"}, {"preparation.insertion_volume_fraction"}},
      {"override without =", {"contact.stiffness"}, {"contact.stiffness", "key=value"}},
  };
  for (const BadCase& c : cases) {
    const std::string msg = error_of(kValid, c.sets);
    ASSERT_FALSE(msg.empty()) << c.name << ": no error";
    for (const std::string& word : c.must_mention)
      EXPECT_NE(msg.find(word), std::string::npos) << c.name << ": '" << word << "' not in: " << msg;
  }
  std::printf("%zu bad inputs rejected with named key, value and allowed range\n", cases.size());
}

TEST(Config, SyntaxErrorGivesLineAndColumn) {
  const std::string msg = error_of("[scene]\ntype = \"simple_shear\n");
  EXPECT_NE(msg.find("test.toml:2"), std::string::npos) << msg;
  EXPECT_NE(msg.find("syntax"), std::string::npos) << msg;
}

TEST(Config, CommandLineExitsNonZeroAndKeepsEarlierOutput) {
  const char* exe = std::getenv("RHEODEM_EXE");
  if (!exe) GTEST_SKIP() << "RHEODEM_EXE not set (ctest sets it)";
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / "rheodem_test_config";
  fs::create_directories(dir);
  const fs::path cfg = dir / "bad.toml", out = dir / "earlier.h5";
  std::ofstream(cfg) << kValid << "\n[output]\nfile = \"" << out.string() << "\"\n";
  std::ofstream(out) << "earlier result";
  const std::string cmd = std::string(exe) + " run " + cfg.string() + " --set contact.restitution=2 2> " +
                          (dir / "err.txt").string();
  const int rc = std::system(cmd.c_str());
  EXPECT_NE(rc, 0);
  std::stringstream err;
  err << std::ifstream(dir / "err.txt").rdbuf();
  EXPECT_NE(err.str().find("contact.restitution"), std::string::npos) << err.str();
  std::stringstream kept;
  kept << std::ifstream(out).rdbuf();
  EXPECT_EQ(kept.str(), "earlier result");
  fs::remove_all(dir);
}
