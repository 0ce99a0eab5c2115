#pragma once
// An image of a particle: which copy of the periodic (or sheared, or rotated) cell it lives in.
// The cell that owns the boundary conditions turns an Image into a transform of position,
// velocity and spin, and maps forces on the image back onto the original. The halo code only
// stores Images; it never needs to know which kind of periodicity made them.
#include <cstdint>

namespace rheodem {

struct Image {
  std::int8_t ix = 0, iy = 0, iz = 0;  // cuboid: translation by (ix Lx, iy Ly, iz Lz) (+ LE shift)
  std::int8_t rot = 0;                 // wedge: rotation by rot * opening angle about z
  bool is_identity() const { return ix == 0 && iy == 0 && iz == 0 && rot == 0; }
};

}  // namespace rheodem
