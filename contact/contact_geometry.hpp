#pragma once
// What a contact law needs to know about one overlapping pair, and what it returns.
//
// Lanes: the force kernel evaluates W contacts at once where the law allows it (see
// ContactLaw::lanes). The same source serves every width: a law part written for a real type R
// is instantiated with R = double (one contact, the API the tests use) and with R = LanesOf<W>
// (W contacts, one per lane). Every lane operation is the IEEE operation of the scalar code
// (the build forbids contracting a*b+c into a fused multiply-add), and lanes never mix, so a
// contact gets bitwise the same result in every form and whichever contacts share its vector.
#include <cmath>
#include <type_traits>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "core/vec3.hpp"

// GCC and Clang vector extensions: plain arithmetic on vectors of doubles (SSE2, AVX2 and
// AVX-512 on x86-64, NEON on arm64); other compilers evaluate one contact at a time. -DRHEODEM_LANES=0 forces
// that too (the results are the same, bit for bit).
#ifndef RHEODEM_LANES
#if defined(__GNUC__)
#define RHEODEM_LANES 1
#else
#define RHEODEM_LANES 0
#endif
#endif

// x86-64 builds with GCC or Clang also compile the kernel for AVX2 and AVX-512 (function
// target attributes) and pick the widest at run time (contact/kernel_isa.hpp).
#if RHEODEM_LANES && defined(__x86_64__) && defined(__GNUC__)
#define RHEODEM_X86_KERNELS 1
#else
#define RHEODEM_X86_KERNELS 0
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
// W contacts, one per lane: W = 2 (SSE2, NEON), 4 (AVX2) or 8 (AVX-512). The force kernel is
// compiled once per width with the instruction set that width needs and picks the widest the
// processor has at run time (see contact/contact_forces.hpp); the law parts below are the same
// source for every width.
template <int W> struct LaneVectors;
template <> struct LaneVectors<2> {
  using Real = double __attribute__((vector_size(16)));
  using Mask = long long __attribute__((vector_size(16)));  // per lane: all ones or zero
};
template <> struct LaneVectors<4> {
  using Real = double __attribute__((vector_size(32)));
  using Mask = long long __attribute__((vector_size(32)));
};
template <> struct LaneVectors<8> {
  using Real = double __attribute__((vector_size(64)));
  using Mask = long long __attribute__((vector_size(64)));
};
template <int W> using LanesOf = typename LaneVectors<W>::Real;
using Lanes = LanesOf<2>;
using LaneMask = LaneVectors<2>::Mask;

template <class V> inline constexpr int lane_width = 0;  // 0: not a lane type
template <> inline constexpr int lane_width<LanesOf<2>> = 2;
template <> inline constexpr int lane_width<LanesOf<4>> = 4;
template <> inline constexpr int lane_width<LanesOf<8>> = 8;
template <class V> concept LaneReal = lane_width<V> > 0;
template <class M> concept LaneMaskType = std::is_same_v<M, LaneVectors<2>::Mask> ||
                                          std::is_same_v<M, LaneVectors<4>::Mask> ||
                                          std::is_same_v<M, LaneVectors<8>::Mask>;
template <LaneReal V> using MaskFor = typename LaneVectors<lane_width<V>>::Mask;

// Vec3 of W contacts, one per lane.
template <LaneReal V>
struct LaneVec3 {
  V x{}, y{}, z{};
};
template <LaneReal V> LaneVec3<V> operator+(const LaneVec3<V>& a, const LaneVec3<V>& b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
template <LaneReal V> LaneVec3<V> operator-(const LaneVec3<V>& a, const LaneVec3<V>& b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
template <LaneReal V> LaneVec3<V> operator-(const LaneVec3<V>& a) { return {-a.x, -a.y, -a.z}; }
template <LaneReal V> LaneVec3<V> operator*(V s, const LaneVec3<V>& a) { return {s * a.x, s * a.y, s * a.z}; }
template <LaneReal V> LaneVec3<V> operator*(double s, const LaneVec3<V>& a) { return {s * a.x, s * a.y, s * a.z}; }
template <LaneReal V> LaneVec3<V>& operator+=(LaneVec3<V>& a, const LaneVec3<V>& b) { return a = a + b; }
template <LaneReal V> LaneVec3<V>& operator-=(LaneVec3<V>& a, const LaneVec3<V>& b) { return a = a - b; }
template <LaneReal V> V dot(const LaneVec3<V>& a, const LaneVec3<V>& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
template <LaneReal V> V norm2(const LaneVec3<V>& a) { return dot(a, a); }
template <LaneReal V> LaneVec3<V> cross(const LaneVec3<V>& a, const LaneVec3<V>& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}

// The IEEE square root per lane. The lane loop is compiled to one vector sqrt by the
// vectoriser in the kernel's instruction set; SSE2 says so directly.
template <LaneReal V>
RHEODEM_INLINE V square_root(V a) {
#if defined(__SSE2__)
  if constexpr (lane_width<V> == 2) return _mm_sqrt_pd(a);
#endif
  V r;
  for (int l = 0; l < lane_width<V>; ++l) r[l] = __builtin_sqrt(a[l]);
  return r;
}
template <LaneReal V>
RHEODEM_INLINE V magnitude(V a) {  // |a| per lane (clears the sign bit, as std::abs does)
  using M = MaskFor<V>;
  return (V)((M)a & ~(M)(-0.0 - V{}));
}
template <LaneReal V>
RHEODEM_INLINE V select(MaskFor<V> m, V a, V b) {
  using M = MaskFor<V>;
  return (V)(((M)a & m) | ((M)b & ~m));
}
template <LaneReal V>
RHEODEM_INLINE LaneVec3<V> select(MaskFor<V> m, const LaneVec3<V>& a, const LaneVec3<V>& b) {
  return {select(m, a.x, b.x), select(m, a.y, b.y), select(m, a.z, b.z)};
}
template <LaneMaskType M>
RHEODEM_INLINE bool any(M m) {
  constexpr int w = sizeof(M) / sizeof(long long);
  long long bits = m[0];
  for (int l = 1; l < w; ++l) bits |= m[l];
  return bits != 0;
}
#else
template <int W> using LanesOf = double;  // never used as lanes: ContactLaw::lanes is false
using Lanes = double;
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
template <LaneReal V> struct LaneTypes<V> {
  using Vec = LaneVec3<V>;
  using Mask = MaskFor<V>;
  static constexpr int width = lane_width<V>;
};
#endif
template <class R> using VecOf = typename LaneTypes<R>::Vec;
template <class R> using MaskOf = typename LaneTypes<R>::Mask;

// a in every lane (a - (+0) is a exactly, -0 included).
template <class R>
R splat(double a) {
  if constexpr (std::is_same_v<R, double>) return a;
  else return a - R{};
}

// Lane l of a, and lane l's Vec3.
inline double lane(double a, int) { return a; }
inline const Vec3& lane(const Vec3& a, int) { return a; }
#if RHEODEM_LANES
template <LaneReal V> double lane(V a, int l) { return a[l]; }
template <LaneReal V> Vec3 lane(const LaneVec3<V>& a, int l) { return {a.x[l], a.y[l], a.z[l]}; }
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
