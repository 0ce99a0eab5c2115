#pragma once
// SS4096's parameters as bench/ss4096.toml gives them to the benchmark and to the program
// (k_n = 1e5, gamma_n = 85.628514 mass-scaled, k_t = 28600, gamma_t = 24.489755, mu = 0.01,
// dt = 1.0190811e-4, skin 0.2, shear rate 0.316), read through the scene reader. The test
// defines RHEODEM_BENCH_DATA (bench/data, beside the TOML).
#include <string>

#include "cases/scene_config.hpp"
#include "core/config.hpp"

namespace rheodem::test {

inline SceneConfig ss4096_scene() {
  Config cfg = Config::from_file(std::string(RHEODEM_BENCH_DATA) + "/../ss4096.toml");
  return read_scene_config(cfg);
}

}  // namespace rheodem::test
