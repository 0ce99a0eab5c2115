#include "engine/wide_integrator.hpp"

#if defined(__x86_64__)
#include <immintrin.h>
#endif

// GCC 12 warns of its own intrinsics' self-initialised "__Y" (a false positive) wherever
// _mm512_permutexvar_pd is inlined.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif

namespace rheodem {

#if defined(__x86_64__)

bool wide_integrator_available() { return __builtin_cpu_supports("avx512f"); }

namespace {

#define RHEODEM_TARGET [[gnu::target("avx512f")]]

// The permutations that spread a vector of 8 per-particle factors over the particles' 24
// components (x, y, z of each in a row): part k holds components 8k .. 8k + 7, and component c
// takes particle c / 3's factor.
struct Spread {
  __m512i part[3];
};

RHEODEM_TARGET inline Spread spread_indices() {
  return {{_mm512_set_epi64(2, 2, 1, 1, 1, 0, 0, 0), _mm512_set_epi64(5, 4, 4, 4, 3, 3, 3, 2),
           _mm512_set_epi64(7, 7, 7, 6, 6, 6, 5, 5)}};
}

// The forces (o = 0) or torques (o = 3) of 8 ForceTorque records R[0..7] as 24 components in a
// row, three vectors: component c is record c / 3's double c % 3 + o. Each vector takes its
// lanes from two or three records.
struct Blocks {
  __m512d part[3];
};

RHEODEM_TARGET inline Blocks shuffle_records(const __m512d R[8], long long o) {
  // part 0: R0[0..2], R1[0..2], R2[0..1]
  __m512d p0 = _mm512_permutex2var_pd(R[0], _mm512_set_epi64(0, 0, 10 + o, 9 + o, 8 + o, 2 + o, 1 + o, 0 + o), R[1]);
  p0 = _mm512_mask_permutexvar_pd(p0, 0xC0, _mm512_set_epi64(1 + o, 0 + o, 0, 0, 0, 0, 0, 0), R[2]);
  // part 1: R2[2], R3[0..2], R4[0..2], R5[0]
  __m512d p1 = _mm512_permutex2var_pd(R[3], _mm512_set_epi64(0, 10 + o, 9 + o, 8 + o, 2 + o, 1 + o, 0 + o, 0), R[4]);
  p1 = _mm512_mask_permutexvar_pd(p1, 0x01, _mm512_set1_epi64(2 + o), R[2]);
  p1 = _mm512_mask_permutexvar_pd(p1, 0x80, _mm512_set1_epi64(0 + o), R[5]);
  // part 2: R5[1..2], R6[0..2], R7[0..2]
  __m512d p2 = _mm512_permutex2var_pd(R[6], _mm512_set_epi64(10 + o, 9 + o, 8 + o, 2 + o, 1 + o, 0 + o, 0, 0), R[7]);
  p2 = _mm512_mask_permutexvar_pd(p2, 0x03, _mm512_set_epi64(0, 0, 0, 0, 0, 0, 2 + o, 1 + o), R[5]);
  return {{p0, p1, p2}};
}

template <bool deferred>
RHEODEM_TARGET std::size_t pass_8(Particles& p, std::size_t first, std::size_t last, double h, double dt, const Vec3& g) {
  if (last - first < 8) return first;
  double* x = &p.x[0].x;
  double* v = &p.v[0].x;
  double* w = &p.w[0].x;
  double* v_half = &p.v_half[0].x;
  double* w_half = &p.w_half[0].x;
  double* ft = &p.ft[0].f.x;
  static_assert(sizeof(ForceTorque) == 8 * sizeof(double), "a ForceTorque record is one 8-double vector");
  const Spread spread = spread_indices();
  const __m512d hv = _mm512_set1_pd(h), dtv = _mm512_set1_pd(dt);
  const __m512d gravity = _mm512_set_pd(0, 0, 0, 0, 0, g.z, g.y, g.x);
  std::size_t i = first;
  for (; i + 8 <= last; i += 8) {
    const __m512d a = _mm512_mul_pd(hv, _mm512_loadu_pd(p.inv_mass.data() + i));     // h / m
    const __m512d b = _mm512_mul_pd(hv, _mm512_loadu_pd(p.inv_inertia.data() + i));  // h / I
    const __m512d mass = _mm512_loadu_pd(p.mass.data() + i);
    __m512d R[8];
    for (int k = 0; k < 8; ++k) R[k] = _mm512_loadu_pd(ft + 8 * (i + k));
    const Blocks f = shuffle_records(R, 0), t = shuffle_records(R, 3);
    for (int part = 0; part < 3; ++part) {
      const std::size_t c = 3 * i + 8 * part;  // the block's first component
      const __m512d dv = _mm512_mul_pd(_mm512_permutexvar_pd(spread.part[part], a), f.part[part]);
      const __m512d dw = _mm512_mul_pd(_mm512_permutexvar_pd(spread.part[part], b), t.part[part]);
      const __m512d vh = deferred ? _mm512_add_pd(_mm512_add_pd(_mm512_loadu_pd(v_half + c), dv), dv)
                                  : _mm512_add_pd(_mm512_loadu_pd(v + c), dv);
      const __m512d wh = deferred ? _mm512_add_pd(_mm512_add_pd(_mm512_loadu_pd(w_half + c), dw), dw)
                                  : _mm512_add_pd(_mm512_loadu_pd(w + c), dw);
      _mm512_storeu_pd(v_half + c, vh);
      _mm512_storeu_pd(w_half + c, wh);
      _mm512_storeu_pd(x + c, _mm512_add_pd(_mm512_loadu_pd(x + c), _mm512_mul_pd(dtv, vh)));
      _mm512_storeu_pd(v + c, _mm512_add_pd(vh, dv));
      _mm512_storeu_pd(w + c, _mm512_add_pd(wh, dw));
    }
    // The forces reset to m g, no torque (the record's last two doubles are padding).
    for (int k = 0; k < 8; ++k)
      _mm512_storeu_pd(ft + 8 * (i + k), _mm512_maskz_mul_pd(0x07, _mm512_permutexvar_pd(_mm512_set1_epi64(k), mass), gravity));
  }
  return i;
}

#undef RHEODEM_TARGET

}  // namespace

// A plain function around the AVX-512 one: GCC ignores a target attribute on the definition of a
// function that the header declared without it, and the intrinsics then fail to compile.
template <bool deferred>
std::size_t kick_drift_and_predict_8(Particles& p, std::size_t first, std::size_t last, double h, double dt, const Vec3& gravity) {
  return pass_8<deferred>(p, first, last, h, dt, gravity);
}

#else

bool wide_integrator_available() { return false; }

template <bool deferred>
std::size_t kick_drift_and_predict_8(Particles&, std::size_t first, std::size_t, double, double, const Vec3&) {
  return first;
}

#endif

template std::size_t kick_drift_and_predict_8<true>(Particles&, std::size_t, std::size_t, double, double, const Vec3&);
template std::size_t kick_drift_and_predict_8<false>(Particles&, std::size_t, std::size_t, double, double, const Vec3&);

}  // namespace rheodem
