#pragma once
// The AVX-512 pair kernel's data movement (contact/contact_forces.hpp, KernelIsa::avx512).
//
// The 8-lane kernel does the scalar law's arithmetic on 8 contacts at once; what decides its
// speed is how the contacts' data reach the lanes. Loading a field of 8 partners one double at a
// time costs a load and a lane insert each, i.e. more than the law itself. So each evaluation
// first copies the particle fields the kernel reads into one record per particle:
//  - PositionRecord (x, y, z, r: 32 bytes), what the distance test reads of a pair;
//  - MotionRecord (v, w, r, m: one 64-byte cache line), what the law reads of a contact.
// Eight records are then loaded whole and transposed in registers into one vector per field.
// The distance test runs on 8 listed pairs at once too, and compresses the touching ones into
// the block's stage (PairBlockStage) with the AVX-512 compress stores. Only the data movement is
// vector code: the law is the same template as for every other width, so the forces are the
// scalar kernel's bits.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "contact/contact_geometry.hpp"
#include "core/particles.hpp"
#include "core/vec3.hpp"

#if defined(__SSE2__)
#include <emmintrin.h>  // the streaming stores of RecordExport
#endif
#if RHEODEM_X86_KERNELS
#include <immintrin.h>
// Functions that use AVX-512 instructions: compiled for them, inlined into the kernel compiled
// for the same set (the kernel runs them only where best_kernel_isa() found them).
#define RHEODEM_AVX512_TARGET "avx512f,avx512dq,avx512vl,avx512bw"
#define RHEODEM_AVX512_INLINE [[gnu::target(RHEODEM_AVX512_TARGET), gnu::always_inline]] inline
#endif

namespace rheodem {

struct alignas(32) PositionRecord {
  double x, y, z, r;
};
struct alignas(64) MotionRecord {
  double vx, vy, vz, wx, wy, wz, r, m;
};

struct RecordExport;

// The records of every particle (owned and ghosts), refilled before each evaluation.
struct ParticleRecords {
  std::vector<PositionRecord> position;
  std::vector<MotionRecord> motion;

  void resize(std::size_t n) {
    position.resize(n);
    motion.resize(n);
  }
  // Particles [begin, end).
  void fill(const Particles& p, std::size_t begin, std::size_t end) {
    for (std::size_t a = begin; a < end; ++a) fill_one(p, a);
  }
  // The listed particles.
  void fill(const Particles& p, const std::vector<std::uint32_t>& which) {
    for (const std::uint32_t a : which) fill_one(p, a);
  }
  // The listed particles, from records that another thread packed (RecordExport).
  void fill(const std::vector<std::uint32_t>& which, const RecordExport& from);

  static PositionRecord position_of(const Particles& p, std::size_t a) {
    const Vec3& x = p.x[a];
    return {x.x, x.y, x.z, p.radius[a]};
  }
  static MotionRecord motion_of(const Particles& p, std::size_t a) {
    const Vec3 &v = p.v[a], &w = p.w[a];
    return {v.x, v.y, v.z, w.x, w.y, w.z, p.radius[a], p.mass[a]};
  }

 private:
  void fill_one(const Particles& p, std::size_t a) {
    position[a] = position_of(p, a);
    motion[a] = motion_of(p, a);
  }
};

// The records of some particles, packed by the thread that writes those particles for a thread
// that reads them (ThreadChunks: the boundary exchange), in the reader's order. The packing
// writes with streaming stores where the processor has them (x86): the lines go to memory
// whole, without first being fetched back from the reader's cache, where the reader's copy of
// the last step still lies; a plain store would have to wait for that line at every step.
struct RecordExport {
  std::vector<PositionRecord> position;
  std::vector<MotionRecord> motion;

  // Packs the records of the listed particles; the reader may copy them once this thread has
  // passed a barrier after this call (the streaming stores are fenced at the end).
  void pack(const Particles& p, const std::vector<std::uint32_t>& which) {
    position.resize(which.size());
    motion.resize(which.size());
    for (std::size_t q = 0; q < which.size(); ++q) {
      store(&position[q], ParticleRecords::position_of(p, which[q]));
      store(&motion[q], ParticleRecords::motion_of(p, which[q]));
    }
#if defined(__SSE2__)
    _mm_sfence();  // streaming stores are weakly ordered: visible before the barrier that follows
#endif
  }

 private:
  template <class Record>
  static void store(Record* to, const Record& r) {
    static_assert(sizeof(Record) % 16 == 0 && alignof(Record) >= 16);
#if defined(__SSE2__)
    const double* from = reinterpret_cast<const double*>(&r);
    double* into = reinterpret_cast<double*>(to);
    for (std::size_t k = 0; k < sizeof(Record) / sizeof(double); k += 2) _mm_stream_pd(into + k, _mm_loadu_pd(from + k));
#else
    *to = r;
#endif
  }
};

inline void ParticleRecords::fill(const std::vector<std::uint32_t>& which, const RecordExport& from) {
  for (std::size_t q = 0; q < which.size(); ++q) {
    position[which[q]] = from.position[q];
    motion[which[q]] = from.motion[q];
  }
}

// One block of listed pairs (at most kPairs) through the 8-lane kernel: the distance test
// compresses the touching pairs here, field by field (structure of arrays, 8 contacts per
// vector); the law adds its results; the scatter reads them contact by contact.
struct PairBlockStage {
  static constexpr std::uint32_t kPairs = 128;    // listed pairs per block: the stage stays in L1
  static constexpr std::uint32_t kCap = kPairs + 8;  // and the padding of a last, partial vector
  enum Field { rx, ry, rz, d2, sx, sy, sz, fx, fy, fz, tix, tiy, tiz, tjx, tjy, tjz, n_fields };
  alignas(64) double data[n_fields][kCap];
  alignas(64) std::uint32_t i[kCap], j[kCap], k[kCap];  // owner, partner, pair of each contact

  double* field(Field f) { return data[f]; }
  std::uint32_t owner(std::uint32_t c) const { return i[c]; }
  std::uint32_t partner(std::uint32_t c) const { return j[c]; }
  std::uint32_t pair(std::uint32_t c) const { return k[c]; }
  Vec3 rij(std::uint32_t c) const { return {data[rx][c], data[ry][c], data[rz][c]}; }
  Vec3 force(std::uint32_t c) const { return {data[fx][c], data[fy][c], data[fz][c]}; }
  Vec3 torque_i(std::uint32_t c) const { return {data[tix][c], data[tiy][c], data[tiz][c]}; }
  Vec3 torque_j(std::uint32_t c) const { return {data[tjx][c], data[tjy][c], data[tjz][c]}; }
  Vec3 spring(std::uint32_t c) const { return {data[sx][c], data[sy][c], data[sz][c]}; }
  // Contacts [n, padded) repeat contact n - 1 (their lanes' results are never read).
  void pad(std::uint32_t n, std::uint32_t padded) {
    for (std::uint32_t c = n; c < padded; ++c) {
      for (int f = rx; f <= d2; ++f) data[f][c] = data[f][n - 1];
      i[c] = i[n - 1];
      j[c] = j[n - 1];
      k[c] = k[n - 1];
    }
  }
};

#if RHEODEM_X86_KERNELS
using Lanes8 = LanesOf<8>;
// The shuffles below take their zero-masking forms with every lane kept: the same instructions,
// without GCC 12's false "may be used uninitialized" warnings from the plain forms' undefined
// pass-through vector.
inline constexpr __mmask8 kAll = 0xff;

// Rows a0..a7 of 4 doubles (at most 32 bytes each) into the columns c0..c3 (lane l = row l).
RHEODEM_AVX512_INLINE void transpose_8x4(const __m256d a[8], __m512d& c0, __m512d& c1, __m512d& c2,
                                         __m512d& c3) {
  const __m512d z0 = _mm512_maskz_insertf64x4(kAll, _mm512_castpd256_pd512(a[0]), a[4], 1);  // row 0 | row 4
  const __m512d z1 = _mm512_maskz_insertf64x4(kAll, _mm512_castpd256_pd512(a[1]), a[5], 1);
  const __m512d z2 = _mm512_maskz_insertf64x4(kAll, _mm512_castpd256_pd512(a[2]), a[6], 1);
  const __m512d z3 = _mm512_maskz_insertf64x4(kAll, _mm512_castpd256_pd512(a[3]), a[7], 1);
  const __m512d t0 = _mm512_maskz_unpacklo_pd(kAll, z0, z1);  // c0 and c2 of rows 0, 1 | 4, 5
  const __m512d t1 = _mm512_maskz_unpackhi_pd(kAll, z0, z1);  // c1 and c3 of rows 0, 1 | 4, 5
  const __m512d t2 = _mm512_maskz_unpacklo_pd(kAll, z2, z3);
  const __m512d t3 = _mm512_maskz_unpackhi_pd(kAll, z2, z3);
  const __m512i even = _mm512_setr_epi64(0, 1, 8, 9, 4, 5, 12, 13);
  const __m512i odd = _mm512_setr_epi64(2, 3, 10, 11, 6, 7, 14, 15);
  c0 = _mm512_permutex2var_pd(t0, even, t2);
  c2 = _mm512_permutex2var_pd(t0, odd, t2);
  c1 = _mm512_permutex2var_pd(t1, even, t3);
  c3 = _mm512_permutex2var_pd(t1, odd, t3);
}

// The position records of particles idx[0..7]: x, y, z, r with lane l = particle idx[l].
RHEODEM_AVX512_INLINE void load_positions(const PositionRecord* rec, const std::uint32_t* idx, __m512d& x,
                                          __m512d& y, __m512d& z, __m512d& r) {
  __m256d a[8];
  for (int l = 0; l < 8; ++l) a[l] = _mm256_load_pd(&rec[idx[l]].x);
  transpose_8x4(a, x, y, z, r);
}

// Vec3 elements idx[0..7] of an array (24 bytes each: masked loads, so nothing past an element
// is read).
RHEODEM_AVX512_INLINE void load_vec3s(const Vec3* v, const std::uint32_t* idx, Lanes8& x, Lanes8& y, Lanes8& z) {
  __m256d a[8];
  for (int l = 0; l < 8; ++l) a[l] = _mm256_maskz_loadu_pd(0x7, &v[idx[l]].x);
  __m512d c0, c1, c2, c3;
  transpose_8x4(a, c0, c1, c2, c3);
  x = (Lanes8)c0;
  y = (Lanes8)c1;
  z = (Lanes8)c2;
}

// The motion records of particles idx[0..7], one vector per field (lane l = particle idx[l]).
struct MotionLanes {
  Lanes8 vx, vy, vz, wx, wy, wz, r, m;
};
RHEODEM_AVX512_INLINE MotionLanes load_motions(const MotionRecord* rec, const std::uint32_t* idx) {
  __m512d a[8];
  for (int l = 0; l < 8; ++l) a[l] = _mm512_load_pd(&rec[idx[l]].vx);
  // 8 x 8 transpose: pairs of rows, then quadruples (fields f and f + 4 together), then halves.
  __m512d t[8];
  for (int p = 0; p < 4; ++p) {
    t[2 * p] = _mm512_maskz_unpacklo_pd(kAll, a[2 * p], a[2 * p + 1]);      // fields 0, 2, 4, 6 of rows 2p, 2p+1
    t[2 * p + 1] = _mm512_maskz_unpackhi_pd(kAll, a[2 * p], a[2 * p + 1]);  // fields 1, 3, 5, 7
  }
  const __m512i even = _mm512_setr_epi64(0, 1, 8, 9, 4, 5, 12, 13);
  const __m512i odd = _mm512_setr_epi64(2, 3, 10, 11, 6, 7, 14, 15);
  // u[q] for rows 0-3 (q < 4) and rows 4-7 (q >= 4): fields (0, 4), (2, 6), (1, 5), (3, 7).
  __m512d u[8];
  for (int h = 0; h < 2; ++h) {
    const int b = 4 * h;
    u[b + 0] = _mm512_permutex2var_pd(t[b + 0], even, t[b + 2]);
    u[b + 1] = _mm512_permutex2var_pd(t[b + 0], odd, t[b + 2]);
    u[b + 2] = _mm512_permutex2var_pd(t[b + 1], even, t[b + 3]);
    u[b + 3] = _mm512_permutex2var_pd(t[b + 1], odd, t[b + 3]);
  }
  MotionLanes out;
  out.vx = (Lanes8)_mm512_maskz_shuffle_f64x2(kAll, u[0], u[4], 0x44);  // field 0
  out.wy = (Lanes8)_mm512_maskz_shuffle_f64x2(kAll, u[0], u[4], 0xEE);  // field 4
  out.vz = (Lanes8)_mm512_maskz_shuffle_f64x2(kAll, u[1], u[5], 0x44);  // field 2
  out.r = (Lanes8)_mm512_maskz_shuffle_f64x2(kAll, u[1], u[5], 0xEE);   // field 6
  out.vy = (Lanes8)_mm512_maskz_shuffle_f64x2(kAll, u[2], u[6], 0x44);  // field 1
  out.wz = (Lanes8)_mm512_maskz_shuffle_f64x2(kAll, u[2], u[6], 0xEE);  // field 5
  out.wx = (Lanes8)_mm512_maskz_shuffle_f64x2(kAll, u[3], u[7], 0x44);  // field 3
  out.m = (Lanes8)_mm512_maskz_shuffle_f64x2(kAll, u[3], u[7], 0xEE);   // field 7
  return out;
}
#endif

}  // namespace rheodem
