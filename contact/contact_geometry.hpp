#pragma once
// What a contact law needs to know about one overlapping pair, and what it returns.
#include "core/vec3.hpp"

namespace rheodem {

struct ContactInput {
  Vec3 n;              // unit normal, from j towards i
  double overlap = 0;  // delta = r_i + r_j - |x_i - x_j| > 0
  Vec3 v_rel;          // v_i - v_j (a Lees-Edwards image carries its velocity jump in v_j)
  Vec3 w_i, w_j;       // angular velocities
  double r_i = 0, r_j = 0;
  double m_eff = 0;    // reduced mass m_i m_j / (m_i + m_j)
  double dt = 0;
  double a_eff() const { return r_i * r_j / (r_i + r_j); }
  // Lever arms from the centres to the contact point, the middle of the overlap. They add up
  // to the centre distance, so tangential forces conserve angular momentum exactly.
  double arm_i() const { return r_i - 0.5 * overlap; }
  double arm_j() const { return r_j - 0.5 * overlap; }
};

struct PairForce {
  Vec3 force;     // on i; j receives -force
  Vec3 torque_i;
  Vec3 torque_j;
};

// Removes the normal component of a spring and restores its length, so that a contact that
// rotates rigidly keeps its stored elastic energy (objective update, Luding 2008).
//
// With e = spring.n and q = e^2 / |spring|^2 the rescale factor is |spring| / |s| = 1/sqrt(1-q)
// (|n| = 1). Between two steps the tangent plane turns by a small angle, so q is tiny (about
// 1e-9 in dense shear) and the series 1 + q/2 + 3q^2/8 + 5q^3/16 is exact to round-off
// (the first omitted term, 35q^4/128, is below 3e-17 for q < 1e-4). That replaces a sqrt and
// a division on the critical path by a few multiplications; 1/|spring|^2 depends only on the
// stored spring, so its division overlaps with the distance sqrt of the same pair.
// Larger turns take the exact formula.
inline Vec3 project_to_tangent_plane(const Vec3& spring, const Vec3& n) {
  const double len2 = norm2(spring);
  if (len2 == 0) return spring;
  const double inv_len2 = 1.0 / len2;
  const double e = dot(spring, n);
  const Vec3 s = spring - e * n;
  const double q = e * e * inv_len2;
  if (q < 1e-4) return (1.0 + q * (0.5 + q * (0.375 + q * 0.3125))) * s;
  const double s2 = norm2(s);
  if (s2 == 0) return s;
  return std::sqrt(len2 / s2) * s;
}

}  // namespace rheodem
