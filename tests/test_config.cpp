// Bad input must give a clear error that names the key, the value and what is allowed, and
// a run with a bad config must exit non-zero without touching an earlier output file.
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

#include "core/config.hpp"
#include "cases/scene_config.hpp"
#include "tests/bad_inputs.hpp"

using namespace rheodem;
using namespace rheodem::test;

namespace {

std::string error_of(const std::string& text, const std::vector<std::string>& sets = {}) {
  try {
    Config cfg = Config::from_string(text, sets, "test.toml");
    read_scene_config(cfg);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

std::string read_all(const std::filesystem::path& p) {
  std::stringstream s;
  s << std::ifstream(p).rdbuf();
  return s.str();
}

// A markdown table cell: newlines shown as \n, pipes escaped.
std::string cell(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '\n') out += "\\n";
    else if (c == '|') out += "\\|";
    else out += c;
  }
  return out;
}

std::string docs_table() {
  std::ostringstream o;
  o << "# Bad inputs and the errors they give\n\n"
    << "Generated from `tests/bad_inputs.hpp` by `test_config` (`RHEODEM_UPDATE_DOCS=1 ctest -R test_config`\n"
    << "rewrites it; the test fails when this file and the list disagree). Each row is one test: in-process the\n"
    << "error must mention the listed words; through `rheodem run` the exit code must be 2, stderr must\n"
    << "mention them, and an earlier output file must be left unchanged. The base config is the small scene\n"
    << "`kValid` in that header; \"input\" is the `--set` override or the replaced file text. Checkpoint files\n"
    << "(truncated, another version, not a checkpoint, missing) are tested in `tests/test_checkpoint.cpp`;\n"
    << "see docs/checkpoints.md.\n\n"
    << "| # | bad input | input | error message |\n|---|---|---|---|\n";
  int k = 0;
  for (const BadCase& c : bad_inputs()) {
    std::string input = c.text;
    for (const auto& set : c.sets) {
      if (!input.empty()) input += ' ';
      input += "--set ";
      input += set;
    }
    o << "| " << ++k << " | " << cell(c.name) << " | `" << cell(input) << "` | "
      << cell(error_of(c.text.empty() ? kValid : c.text, c.sets)) << " |\n";
  }
  return o.str();
}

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
  const std::vector<BadCase>& cases = bad_inputs();
  for (const BadCase& c : cases) {
    const std::string msg = error_of(c.text.empty() ? kValid : c.text, c.sets);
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

TEST(Config, DocsTableMatchesTheBadInputs) {
  const char* src = std::getenv("RHEODEM_SOURCE");
  if (!src) GTEST_SKIP() << "RHEODEM_SOURCE not set (ctest sets it)";
  const std::filesystem::path doc = std::filesystem::path(src) / "docs" / "bad_inputs.md";
  const std::string table = docs_table();
  if (std::getenv("RHEODEM_UPDATE_DOCS")) std::ofstream(doc) << table;
  EXPECT_EQ(read_all(doc), table) << "docs/bad_inputs.md is out of date: RHEODEM_UPDATE_DOCS=1 ctest -R test_config";
  EXPECT_GE(bad_inputs().size(), 30u);
}

// Every bad input through the program: exit code 2, the message on stderr, and an output file
// of an earlier run left exactly as it was. Start-up (MPI) takes most of each run's ~0.5 s of
// wall time but little CPU, so four run at once, each in its own directory.
TEST(Config, EveryBadInputThroughTheCommandLineKeepsEarlierOutput) {
  const char* exe = std::getenv("RHEODEM_EXE");
  if (!exe) GTEST_SKIP() << "RHEODEM_EXE not set (ctest sets it)";
  namespace fs = std::filesystem;
  const fs::path root = fs::temp_directory_path() / "rheodem_test_bad_inputs";
  fs::remove_all(root);
  struct Outcome {
    int rc = 0;
    std::string message, earlier;
    long files = 0;
  };
  const auto& cases = bad_inputs();
  std::vector<Outcome> outcome(cases.size());
  auto try_case = [&](std::size_t k) {
    const BadCase& c = cases[k];
    const fs::path dir = root / std::to_string(k);
    fs::create_directories(dir);
    const fs::path cfg = dir / "test.toml", out = dir / "earlier.h5", err = dir / "err.txt";
    std::ofstream(out) << "earlier result";
    std::ofstream(cfg) << (c.text.empty() ? kValid : c.text) << "\n[output]\nfile = \"" << out.string() << "\"\n";
    std::string cmd = std::string(exe) + " run " + cfg.string();
    for (const auto& set : c.sets) cmd += " --set '" + set + "'";
    outcome[k].rc = std::system((cmd + " > /dev/null 2> " + err.string()).c_str());
    outcome[k].message = read_all(err);
    outcome[k].earlier = read_all(out);
    outcome[k].files = std::distance(fs::directory_iterator(dir), fs::directory_iterator{});
  };
  const std::size_t lanes = 4;
  std::vector<std::thread> workers;
  for (std::size_t lane = 0; lane < lanes; ++lane)
    workers.emplace_back([&, lane] {
      for (std::size_t k = lane; k < cases.size(); k += lanes) try_case(k);
    });
  for (auto& w : workers) w.join();
  for (std::size_t k = 0; k < cases.size(); ++k) {
    const BadCase& c = cases[k];
    const Outcome& o = outcome[k];
    EXPECT_TRUE(WIFEXITED(o.rc) && WEXITSTATUS(o.rc) == 2) << c.name << ": exit status " << o.rc;
    for (const std::string& word : c.must_mention)
      EXPECT_NE(o.message.find(word), std::string::npos) << c.name << ": '" << word << "' not in: " << o.message;
    EXPECT_EQ(o.earlier, "earlier result") << c.name << " changed the earlier output";
    EXPECT_EQ(o.files, 3) << c.name << " left files behind";
  }
  fs::remove_all(root);
}

TEST(Config, SteadyWindowThatFillsTheRunExactlyIsAccepted) {
  // 0.1 + 0.2 > 0.3 in floating point: a window that ends exactly at the end of the run is valid.
  Config cfg = Config::from_string(kValid, {"run.strain=0.3", "steady.min_strain=0.1", "steady.window_strain=0.2"},
                                   "test.toml");
  EXPECT_NO_THROW(read_scene_config(cfg));
}
