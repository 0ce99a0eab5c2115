#include "cases/packing.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <numbers>
#include <random>
#include <sstream>
#include <stdexcept>
#include <unordered_map>
#include <vector>

namespace rheodem {

namespace {
Packing insert_at_random(const std::vector<double>& radius, double density, double phi, std::mt19937_64& rng);
}

Packing random_packing(std::int64_t count, double d_min, double d_max, double density, double phi,
                       std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<double> radius(count);
  for (auto& r : radius) r = 0.5 * (d_min + (d_max - d_min) * unit(rng));
  return insert_at_random(radius, density, phi, rng);  // positions continue the same stream
}

std::vector<double> bidisperse_radii(std::int64_t count, std::int64_t n_large, double d_small, double d_large) {
  std::vector<double> r(count, 0.5 * d_small);
  std::fill(r.begin(), r.begin() + n_large, 0.5 * d_large);
  return r;
}

Packing random_packing(const std::vector<double>& radius, double density, double phi, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  return insert_at_random(radius, density, phi, rng);
}

namespace {

Packing insert_at_random(const std::vector<double>& radius, double density, double phi, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const auto count = static_cast<std::int64_t>(radius.size());
  double solid = 0, d_max = 0;
  for (double r : radius) {
    solid += 4.0 / 3.0 * std::numbers::pi * r * r * r;
    d_max = std::max(d_max, 2 * r);
  }
  // Insert large particles first: they are the hardest to place.
  std::vector<std::int64_t> order(count);
  for (std::int64_t i = 0; i < count; ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](auto a, auto b) { return radius[a] > radius[b]; });

  const double L = std::cbrt(solid / phi);
  const double cell = d_max;
  const int nc = std::max(1, static_cast<int>(L / cell));
  const double cw = L / nc;
  std::vector<std::vector<std::int64_t>> grid(static_cast<std::size_t>(nc) * nc * nc);
  std::vector<Vec3> pos(count);
  auto cell_of = [&](double c) { return std::min(nc - 1, static_cast<int>(c / cw)); };
  auto wrapd = [&](double d) { return d - L * std::round(d / L); };

  for (std::int64_t idx : order) {
    const double r = radius[idx];
    bool placed = false;
    for (int attempt = 0; attempt < 100000 && !placed; ++attempt) {
      const Vec3 x{L * unit(rng), L * unit(rng), L * unit(rng)};
      const int cx = cell_of(x.x), cy = cell_of(x.y), cz = cell_of(x.z);
      bool ok = true;
      for (int dz = -1; dz <= 1 && ok; ++dz)
        for (int dy = -1; dy <= 1 && ok; ++dy)
          for (int dx = -1; dx <= 1 && ok; ++dx) {
            const int gx = (cx + dx + nc) % nc, gy = (cy + dy + nc) % nc, gz = (cz + dz + nc) % nc;
            for (std::int64_t o : grid[(static_cast<std::size_t>(gz) * nc + gy) * nc + gx]) {
              const Vec3 d{wrapd(x.x - pos[o].x), wrapd(x.y - pos[o].y), wrapd(x.z - pos[o].z)};
              const double s = r + radius[o];
              if (norm2(d) < s * s) { ok = false; break; }
            }
          }
      if (!ok) continue;
      pos[idx] = x;
      grid[(static_cast<std::size_t>(cz) * nc + cy) * nc + cx].push_back(idx);
      placed = true;
    }
    if (!placed)
      throw std::runtime_error("random insertion failed to place particle " + std::to_string(idx) +
                               ": lower preparation.insertion_volume_fraction (now " + std::to_string(phi) + ")");
  }
  Packing out;
  out.box = {L, L, L};
  for (std::int64_t i = 0; i < count; ++i) out.particles.add(i, radius[i], density, pos[i]);
  return out;
}

}  // namespace

Packing read_start_file(const std::string& path, double density) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open particle start file '" + path + "'");
  std::string header;
  std::getline(in, header);
  std::unordered_map<std::string, double> kv;
  {
    std::istringstream hs(header);
    std::string tok;
    while (hs >> tok) {
      const auto eq = tok.find('=');
      if (eq == std::string::npos) continue;
      try { kv[tok.substr(0, eq)] = std::stod(tok.substr(eq + 1)); } catch (...) {}
    }
  }
  for (const char* key : {"Lx", "Ly", "Lz"})
    if (!kv.count(key))
      throw std::runtime_error("start file '" + path + "': header line must give " + key + "=<length>");
  Packing out;
  out.box = {kv["Lx"], kv["Ly"], kv["Lz"]};
  if (kv.count("gammadot")) out.shear_rate_in_file = kv["gammadot"];
  std::string line;
  long line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ls(line);
    std::int64_t id;
    double x, y, z, r, vx, vy, vz;
    if (!(ls >> id >> x >> y >> z >> r >> vx >> vy >> vz) || r <= 0)
      throw std::runtime_error("start file '" + path + "' line " + std::to_string(line_no) +
                               ": expected 'id x y z radius vx vy vz' with radius > 0");
    out.particles.add(id, r, density, {x, y, z}, {vx, vy, vz});
  }
  if (out.particles.n_owned == 0) throw std::runtime_error("start file '" + path + "' holds no particles");
  return out;
}

}  // namespace rheodem
