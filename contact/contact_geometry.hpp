#pragma once
// What a contact law needs to know about one overlapping pair, and what it returns.
//
// Lanes: the force kernel evaluates two contacts at once where the law allows it (see
// ContactLaw::lanes). The same source serves both: a law part written for a real type R is
// instantiated with R = double (one contact, the API the tests use) and with R = Lanes (two
// contacts, one per lane). Every lane operation is the IEEE operation of the scalar code, and
// lanes never mix, so a contact gets bitwise the same result in either form and whichever
// contact shares its vector.
#include <cmath>
#include <type_traits>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "core/vec3.hpp"

// GCC and Clang vector extensions: plain arithmetic on pairs of doubles (SSE2 on x86-64,
// NEON on arm64); other compilers evaluate one contact at a time. -DRHEODEM_LANES=0 forces
// that too (the results are the same, bit for bit).
#ifndef RHEODEM_LANES
#if defined(__GNUC__)
#define RHEODEM_LANES 1
#else
#define RHEODEM_LANES 0
#endif
#endif

// The pair loop relies on the whole law being inlined into it (its values then stay in
// registers); GCC's size heuristics would otherwise call the two-lane law out of line.
#if defined(__GNUC__)
#define RHEODEM_INLINE [[gnu::always_inline]] inline
#else
#define RHEODEM_INLINE inline
#endif

namespace rheodem {

#if RHEODEM_LANES
using Lanes = double __attribute__((vector_size(16)));
using LaneMask = long long __attribute__((vector_size(16)));  // per lane: all ones or zero

// Vec3 of two contacts, one per lane.
struct LaneVec3 {
  Lanes x{}, y{}, z{};
};
inline LaneVec3 operator+(const LaneVec3& a, const LaneVec3& b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline LaneVec3 operator-(const LaneVec3& a, const LaneVec3& b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline LaneVec3 operator-(const LaneVec3& a) { return {-a.x, -a.y, -a.z}; }
inline LaneVec3 operator*(Lanes s, const LaneVec3& a) { return {s * a.x, s * a.y, s * a.z}; }
inline LaneVec3 operator*(double s, const LaneVec3& a) { return {s * a.x, s * a.y, s * a.z}; }
inline LaneVec3& operator+=(LaneVec3& a, const LaneVec3& b) { return a = a + b; }
inline LaneVec3& operator-=(LaneVec3& a, const LaneVec3& b) { return a = a - b; }
inline Lanes dot(const LaneVec3& a, const LaneVec3& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline Lanes norm2(const LaneVec3& a) { return dot(a, a); }
inline LaneVec3 cross(const LaneVec3& a, const LaneVec3& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}

inline Lanes square_root(Lanes a) {
#if defined(__SSE2__)
  return _mm_sqrt_pd(a);
#else
  return Lanes{std::sqrt(a[0]), std::sqrt(a[1])};
#endif
}
inline Lanes magnitude(Lanes a) {  // |a| per lane (clears the sign bit, as std::abs does)
  return (Lanes)((LaneMask)a & ~(LaneMask)Lanes{-0.0, -0.0});
}
inline Lanes select(LaneMask m, Lanes a, Lanes b) { return (Lanes)(((LaneMask)a & m) | ((LaneMask)b & ~m)); }
inline LaneVec3 select(LaneMask m, const LaneVec3& a, const LaneVec3& b) {
  return {select(m, a.x, b.x), select(m, a.y, b.y), select(m, a.z, b.z)};
}
inline bool any(LaneMask m) { return (m[0] | m[1]) != 0; }
#else
using Lanes = double;  // never used as lanes: ContactLaw::lanes is false
#endif

// The scalar forms of the same helpers.
inline double square_root(double a) { return std::sqrt(a); }
inline double magnitude(double a) { return std::abs(a); }
inline double select(bool m, double a, double b) { return m ? a : b; }
inline Vec3 select(bool m, const Vec3& a, const Vec3& b) { return m ? a : b; }
inline bool any(bool m) { return m; }

// The vector and comparison types that go with a real type.
template <class R> struct LaneTypes { using Vec = Vec3; using Mask = bool; static constexpr int width = 1; };
#if RHEODEM_LANES
template <> struct LaneTypes<Lanes> { using Vec = LaneVec3; using Mask = LaneMask; static constexpr int width = 2; };
#endif
template <class R> using VecOf = typename LaneTypes<R>::Vec;
template <class R> using MaskOf = typename LaneTypes<R>::Mask;

// a in every lane.
template <class R>
R splat(double a) {
  if constexpr (std::is_same_v<R, double>) return a;
  else return R{a, a};
}

// Packs a into lane 0 and b into lane 1 (one contact: a alone), and takes lane l apart again.
template <class R>
R pack(double a, [[maybe_unused]] double b) {
  if constexpr (std::is_same_v<R, double>) return a;
  else return R{a, b};
}
template <class R>
VecOf<R> pack(const Vec3& a, [[maybe_unused]] const Vec3& b) {
  if constexpr (std::is_same_v<R, double>) return a;
  else return {R{a.x, b.x}, R{a.y, b.y}, R{a.z, b.z}};
}
inline double lane(double a, int) { return a; }
inline const Vec3& lane(const Vec3& a, int) { return a; }
#if RHEODEM_LANES
inline double lane(Lanes a, int l) { return a[l]; }
inline Vec3 lane(const LaneVec3& a, int l) { return {a.x[l], a.y[l], a.z[l]}; }
#endif

template <class R>
struct ContactInputT {
  VecOf<R> n;     // unit normal, from j towards i
  R overlap{};    // delta = r_i + r_j - |x_i - x_j| > 0
  VecOf<R> v_rel; // v_i - v_j (a Lees-Edwards image carries its velocity jump in v_j)
  VecOf<R> w_i, w_j;  // angular velocities
  R r_i{}, r_j{};
  R m_eff{};      // reduced mass m_i m_j / (m_i + m_j)
  double dt = 0;
  R a_eff() const { return r_i * r_j / (r_i + r_j); }
  // Lever arms from the centres to the contact point, the middle of the overlap. They add up
  // to the centre distance, so tangential forces conserve angular momentum exactly.
  R arm_i() const { return r_i - 0.5 * overlap; }
  R arm_j() const { return r_j - 0.5 * overlap; }
};
using ContactInput = ContactInputT<double>;

template <class R>
struct PairForceT {
  VecOf<R> force;     // on i; j receives -force
  VecOf<R> torque_i;
  VecOf<R> torque_j;
};
using PairForce = PairForceT<double>;

// Removes the normal component of a spring and restores its length, so that a contact that
// rotates rigidly keeps its stored elastic energy (objective update, Luding 2008).
//
// With e = spring.n and q = e^2 / |spring|^2 the rescale factor is |spring| / |s| = 1/sqrt(1-q)
// (|n| = 1). Between two steps the tangent plane turns by a small angle, so q is tiny (about
// 1e-9 in dense shear) and the series 1 + q/2 + 3q^2/8 + 5q^3/16 is exact to round-off
// (the first omitted term, 35q^4/128, is below 3e-17 for q < 1e-4). That replaces a sqrt and
// a division on the critical path by a few multiplications; 1/|spring|^2 depends only on the
// stored spring, so its division overlaps with the distance sqrt of the same pair.
// Larger turns take the exact formula; a spring exactly along n (s = 0) is left at zero.
template <class R>
RHEODEM_INLINE VecOf<R> project_to_tangent_plane(const VecOf<R>& spring, const VecOf<R>& n) {
  const R len2 = norm2(spring);
  const MaskOf<R> fresh = len2 == 0.0;  // no spring yet: nothing to turn
  const R inv_len2 = 1.0 / select(fresh, splat<R>(1.0), len2);
  const R e = dot(spring, n);
  const VecOf<R> s = spring - e * n;
  const R q = e * e * inv_len2;
  // (1 + q/2) + q^2 (3/8 + 5q/16): two products deep instead of Horner's three.
  R scale = (1.0 + 0.5 * q) + (q * q) * (0.375 + 0.3125 * q);
  const MaskOf<R> large = q >= 1e-4;
  if (any(large)) {
    const R s2 = norm2(s);
    const MaskOf<R> zero = s2 == 0.0;
    const R exact = square_root(len2 / select(zero, splat<R>(1.0), s2));
    scale = select(large, select(zero, splat<R>(1.0), exact), scale);
  }
  return select(fresh, spring, scale * s);
}
inline Vec3 project_to_tangent_plane(const Vec3& spring, const Vec3& n) {
  return project_to_tangent_plane<double>(spring, n);
}

}  // namespace rheodem
