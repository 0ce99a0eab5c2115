#pragma once
// The SS4096 start (bench/data/ss4096_start.txt) tiled copies x copies x copies times, so every
// size runs the same local flow: the same density, contact network, velocity fluctuations and
// shear rate (the copies' x velocities follow the streaming profile rate * y of the larger box),
// with SS4096's contact parameters and time step (bench/ss4096.toml).
#include <cstdint>
#include <string>

#include "cases/packing.hpp"
#include "core/particles.hpp"
#include "core/periodic_cell.hpp"
#include "contact/contact_parameters.hpp"

namespace rheodem::bench {

constexpr double kShearRate = 0.316;
constexpr double kTimeStep = 1.0190811e-4;
constexpr double kSkin = 0.2;

inline Particles tiled(const Packing& start, int copies, double rate = kShearRate) {
  const Particles& s = start.particles;
  const Vec3 L = start.box;
  Particles p;
  std::int64_t next_id = 0;
  for (int c = 0; c < copies; ++c)
    for (int b = 0; b < copies; ++b)
      for (int a = 0; a < copies; ++a)
        for (std::size_t i = 0; i < s.n_owned; ++i) {
          const Vec3 shift{a * L.x, b * L.y, c * L.z};
          p.add(next_id++, s.radius[i], 1.0, s.x[i] + shift, s.v[i] + Vec3{rate * shift.y, 0, 0}, s.w[i]);
        }
  return p;
}

inline ContactParams ss4096_contact() {
  ContactParams cp;
  cp.damping = DampingMode::mass_scaled;
  cp.normal.k1 = cp.normal.k2max = 1e5;
  cp.normal.gamma = 85.628514;
  cp.tangential = {28600, 24.489755, 0.01, 0.01};
  return cp;
}

// The tiled box with Lees-Edwards images sheared at `rate`.
inline PeriodicCell sheared_cell(const Packing& start, int copies, double rate = kShearRate) {
  PeriodicCell cell(copies * start.box, {true, true, true});
  cell.enable_lees_edwards(rate);
  return cell;
}

}  // namespace rheodem::bench
