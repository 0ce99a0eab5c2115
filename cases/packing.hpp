#pragma once
// Initial particle configurations: random non-overlapping insertion (reproducible from a
// seed) and the shared benchmark's start file.
#include <cstdint>
#include <string>
#include <vector>

#include "core/particles.hpp"

namespace rheodem {

struct Packing {
  Particles particles;
  Vec3 box;
  double shear_rate_in_file = 0;  // from the start file's header, if any
};

// Diameters uniform in [d_min, d_max]; a cubic periodic box sized for volume fraction phi;
// positions drawn at random and rejected on overlap.
Packing random_packing(std::int64_t count, double d_min, double d_max, double density, double phi,
                       std::uint64_t seed);
// The same insertion for given radii (e.g. a bidisperse mixture): particle i gets radii[i].
Packing random_packing(const std::vector<double>& radii, double density, double phi, std::uint64_t seed);
// n_large spheres of diameter d_large first, then count - n_large of diameter d_small.
std::vector<double> bidisperse_radii(std::int64_t count, std::int64_t n_large, double d_small, double d_large);

// Reads "id x y z radius vx vy vz" rows after a header line that names Lx= Ly= Lz= (and
// optionally gammadot=), as in bench/data/ss4096_start.txt.
Packing read_start_file(const std::string& path, double density);

}  // namespace rheodem
