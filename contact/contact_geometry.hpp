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
inline Vec3 project_to_tangent_plane(const Vec3& spring, const Vec3& n) {
  const double len2 = norm2(spring);
  if (len2 == 0) return spring;
  Vec3 s = spring - dot(spring, n) * n;
  const double s2 = norm2(s);
  if (s2 == 0) return s;
  return std::sqrt(len2 / s2) * s;
}

}  // namespace rheodem
