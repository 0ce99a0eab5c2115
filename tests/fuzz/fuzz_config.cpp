// libFuzzer target: the config reader (TOML parsing, typed getters, scene validation) must turn
// any input into either a valid SceneConfig or a ConfigError; anything else (a crash, another
// exception, a sanitizer report) is a bug.
#include <cstddef>
#include <cstdint>
#include <string>

#include "core/config.hpp"
#include "cases/scene_config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    rheodem::Config cfg = rheodem::Config::from_string(text, {}, "fuzz.toml");
    rheodem::read_scene_config(cfg);
  } catch (const rheodem::ConfigError&) {
  }
  return 0;
}
