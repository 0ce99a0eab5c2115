#include "core/neighbor_list.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#if defined(__x86_64__)
#include <immintrin.h>
#endif

#include "core/threads.hpp"

namespace rheodem {

namespace {

// A particle looking for its partners, and the tests it applies (NeighborList::build).
struct Seeker {
  double x, y, z, r, skin;
  std::int64_t id;
  std::uint32_t index, n_owned;
};

// The cells' members in member order, one array per field.
struct Members {
  const double *x, *y, *z, *r;
  const std::int64_t* id;
  const std::uint32_t* index;
};

// The 3 x 3 rows of cells around a particle's cell: the three cells of a row along x are
// adjacent in member order, so each (dy, dz) is one run of members [first, last).
struct StencilRuns {
  std::uint32_t first[9], last[9];
  int count = 0;
  std::size_t members = 0;
};

StencilRuns stencil_runs(const int nc[3], const std::uint32_t* cell_first, std::uint32_t cell) {
  const int cx = static_cast<int>(cell % nc[0]), cy = static_cast<int>((cell / nc[0]) % nc[1]),
            cz = static_cast<int>(cell / (nc[0] * nc[1]));
  const int x0 = std::max(cx - 1, 0), x1 = std::min(cx + 1, nc[0] - 1);
  const int y0 = std::max(cy - 1, 0), y1 = std::min(cy + 1, nc[1] - 1);
  const int z0 = std::max(cz - 1, 0), z1 = std::min(cz + 1, nc[2] - 1);
  StencilRuns runs;
  for (int z = z0; z <= z1; ++z)
    for (int y = y0; y <= y1; ++y) {
      const std::size_t row = (static_cast<std::size_t>(z) * nc[1] + y) * nc[0];
      runs.first[runs.count] = cell_first[row + x0];
      runs.last[runs.count] = cell_first[row + x1 + 1];
      runs.members += runs.last[runs.count] - runs.first[runs.count];
      ++runs.count;
    }
  return runs;
}

// A member is a partner if it lies within the cut-off and comes before the seeker in memory (an
// owned particle: lower index) or has the higher id (a ghost: the rule the ranks share, header).
// Both tests are made for every member and the member is written whether it passes or not, the
// count advancing only if it does: no branch on the outcome, which is a coin flip for the branch
// predictor (most members of the 27 cells lie beyond the cut-off, in no predictable order).
std::size_t partners_scalar(const Members& c, const Seeker& s, const StencilRuns& runs, std::uint32_t* __restrict into) {
  std::size_t n_found = 0;
  for (int k = 0; k < runs.count; ++k)
    for (std::uint32_t m = runs.first[k]; m < runs.last[k]; ++m) {
      const double cut = s.r + c.r[m] + s.skin;
      const double dx = c.x[m] - s.x, dy = c.y[m] - s.y, dz = c.z[m] - s.z;
      const std::uint32_t a = c.index[m];
      const bool keep = (dx * dx + dy * dy + dz * dz < cut * cut) & (a < s.n_owned ? a < s.index : c.id[m] > s.id);
      into[n_found] = a;
      n_found += keep;
    }
  return n_found;
}

#if defined(__x86_64__)
// The same tests for 8 members at once (the same IEEE operations in the same order, so the same
// outcome): the passing members compressed into a register and stored whole, 8 slots, of which
// the next store overwrites those past the count (`into` has 8 slots of room at the end). A
// compressing store to memory would be shorter but is slow on AMD Zen 4.
[[gnu::target("avx512f,avx512vl")]] std::size_t partners_avx512(const Members& c, const Seeker& s,
                                                                const StencilRuns& runs, std::uint32_t* into) {
  const __m512d xi = _mm512_set1_pd(s.x), yi = _mm512_set1_pd(s.y), zi = _mm512_set1_pd(s.z);
  const __m512d ri = _mm512_set1_pd(s.r), skin = _mm512_set1_pd(s.skin);
  const __m512i id_i = _mm512_set1_epi64(s.id);
  const __m256i index_i = _mm256_set1_epi32(static_cast<int>(s.index));
  const __m256i n_owned = _mm256_set1_epi32(static_cast<int>(s.n_owned));
  std::size_t n_found = 0;
  for (int k = 0; k < runs.count; ++k)
    for (std::uint32_t m = runs.first[k]; m < runs.last[k]; m += 8) {
      const std::uint32_t left = runs.last[k] - m;
      const __mmask8 in_run = left >= 8 ? 0xff : static_cast<__mmask8>((1u << left) - 1);
      const __m512d r = _mm512_maskz_loadu_pd(in_run, c.r + m);
      const __m512d cut = _mm512_add_pd(_mm512_add_pd(ri, r), skin);
      const __m512d dx = _mm512_sub_pd(_mm512_maskz_loadu_pd(in_run, c.x + m), xi);
      const __m512d dy = _mm512_sub_pd(_mm512_maskz_loadu_pd(in_run, c.y + m), yi);
      const __m512d dz = _mm512_sub_pd(_mm512_maskz_loadu_pd(in_run, c.z + m), zi);
      const __m512d d2 = _mm512_add_pd(_mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy)), _mm512_mul_pd(dz, dz));
      const __mmask8 near = _mm512_mask_cmp_pd_mask(in_run, d2, _mm512_mul_pd(cut, cut), _CMP_LT_OQ);
      const __m256i a = _mm256_maskz_loadu_epi32(in_run, c.index + m);
      const __mmask8 owned = _mm256_cmplt_epu32_mask(a, n_owned);
      const __mmask8 earlier = _mm256_cmplt_epu32_mask(a, index_i);
      const __mmask8 higher_id = _mm512_cmpgt_epi64_mask(_mm512_maskz_loadu_epi64(in_run, c.id + m), id_i);
      const __mmask8 keep = near & ((owned & earlier) | (static_cast<__mmask8>(~owned) & higher_id));
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(into + n_found), _mm256_maskz_compress_epi32(keep, a));
      n_found += static_cast<std::size_t>(__builtin_popcount(keep));
    }
  return n_found;
}

bool cpu_has_avx512_search() { return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512vl"); }
#else
bool cpu_has_avx512_search() { return false; }
#endif

}  // namespace

NeighborList::NeighborList(double skin) : skin_(skin), wide_search_(cpu_has_avx512_search()) {}

void NeighborList::use_wide_search(bool on) { wide_search_ = on && cpu_has_avx512_search(); }

void NeighborList::build(const Particles& p, const Vec3& lo, const Vec3& hi) {
  const std::size_t n = p.size(), n_owned = p.n_owned;
  double r_max = 0;
  for (std::size_t a = 0; a < n; ++a) r_max = std::max(r_max, p.radius[a]);
  const double cell_size = 2.0 * r_max + skin_;

  int nc[3];
  double inv_w[3];
  for (int d = 0; d < 3; ++d) {
    const double L = hi[d] - lo[d];
    nc[d] = std::max(1, static_cast<int>(std::floor(L / cell_size)));
    inv_w[d] = nc[d] / L;
  }
  auto cell_coord = [&](const Vec3& x, int d) {
    int c = static_cast<int>(std::floor((x[d] - lo[d]) * inv_w[d]));
    return std::clamp(c, 0, nc[d] - 1);  // particles just outside [lo, hi) join the edge cell
  };
  const std::size_t ncell = static_cast<std::size_t>(nc[0]) * nc[1] * nc[2];

  // Counting sort of particles into cells (members of a cell in increasing index).
  std::vector<std::uint32_t> cell_of(n);
  cell_first_.assign(ncell + 1, 0);
  for (std::size_t a = 0; a < n; ++a) {
    const Vec3& x = p.x[a];
    cell_of[a] = static_cast<std::uint32_t>((cell_coord(x, 2) * nc[1] + cell_coord(x, 1)) * nc[0] +
                                            cell_coord(x, 0));
    ++cell_first_[cell_of[a] + 1];
  }
  for (std::size_t c = 0; c < ncell; ++c) cell_first_[c + 1] += cell_first_[c];
  cell_members_.resize(n);
  {
    std::vector<std::uint32_t> fill(cell_first_.begin(), cell_first_.end() - 1);
    for (std::size_t a = 0; a < n; ++a) cell_members_[fill[cell_of[a]]++] = static_cast<std::uint32_t>(a);
  }

  // The members' positions, radii and ids copied in member order, one array per field, so the
  // search reads them in sequence (8 at a time with AVX-512) instead of gathering them from the
  // particle arrays.
  for (auto* v : {&cell_x_, &cell_y_, &cell_z_, &cell_r_}) v->resize(n);
  cell_id_.resize(n);
  for (std::size_t m = 0; m < n; ++m) {
    const std::uint32_t a = cell_members_[m];
    cell_x_[m] = p.x[a].x;
    cell_y_[m] = p.x[a].y;
    cell_z_[m] = p.x[a].z;
    cell_r_[m] = p.radius[a];
    cell_id_[m] = p.id[a];
  }

  // The partners of owned particle i, in cell order: appended to `out`. A partner comes before i
  // in memory where it is owned, so the pair loop meets each particle first as the owner of its
  // pairs, in memory order, and as a partner only after that: at 262144 particles its lines are
  // then still in cache where a partner of higher index would be a first touch out of order
  // (docs/performance.md, "Cost against system size").
  const Members members{cell_x_.data(), cell_y_.data(), cell_z_.data(), cell_r_.data(), cell_id_.data(), cell_members_.data()};
  auto find_partners = [&](std::size_t i, std::vector<std::uint32_t>& found, std::vector<std::uint32_t>& out) {
    const StencilRuns runs = stencil_runs(nc, cell_first_.data(), cell_of[i]);
    if (found.size() < runs.members + 8) found.resize(runs.members + 8);
    const Seeker s{p.x[i].x, p.x[i].y, p.x[i].z, p.radius[i], skin_, p.id[i], static_cast<std::uint32_t>(i),
                   static_cast<std::uint32_t>(n_owned)};
#if defined(__x86_64__)
    const std::size_t n_found =
        wide_search_ ? partners_avx512(members, s, runs, found.data()) : partners_scalar(members, s, runs, found.data());
#else
    const std::size_t n_found = partners_scalar(members, s, runs, found.data());
#endif
    out.insert(out.end(), found.data(), found.data() + n_found);
  };
  // Threads search contiguous ranges of owned particles into their own lists, joined in range
  // order: the same list for any number of threads.
  first_.assign(n_owned + 1, 0);
  partner_.clear();
  const int n_threads = omp_threads();
  if (n_threads == 1) {
    std::vector<std::uint32_t> found;
    for (std::size_t i = 0; i < n_owned; ++i) {
      find_partners(i, found, partner_);
      first_[i + 1] = static_cast<std::uint32_t>(partner_.size());
    }
  } else {
    std::vector<std::vector<std::uint32_t>> found(n_threads);
    std::vector<std::size_t> range(n_threads + 1);
#pragma omp parallel num_threads(n_threads)
    {
      const int t = omp_thread_id(), team = omp_team_size();
      std::vector<std::uint32_t> scratch;
      for (int r = t; r < n_threads; r += team) {
        std::vector<std::uint32_t>& mine = found[r];
        const std::size_t i0 = n_owned * r / n_threads, i1 = n_owned * (r + 1) / n_threads;
        for (std::size_t i = i0; i < i1; ++i) {
          find_partners(i, scratch, mine);
          first_[i + 1] = static_cast<std::uint32_t>(mine.size());  // relative to the range, for now
        }
      }
#pragma omp barrier
#pragma omp single
      {
        range[0] = 0;
        for (int r = 0; r < n_threads; ++r) range[r + 1] = range[r] + found[r].size();
        partner_.resize(range[n_threads]);
      }
      for (int r = t; r < n_threads; r += team) {
        std::copy(found[r].begin(), found[r].end(), partner_.begin() + range[r]);
        const std::size_t i0 = n_owned * r / n_threads, i1 = n_owned * (r + 1) / n_threads;
        for (std::size_t i = i0; i < i1; ++i) first_[i + 1] += static_cast<std::uint32_t>(range[r]);
      }
#pragma omp barrier
#pragma omp single
      resize_pair_arrays();
      // The per-pair arrays of each range set by its thread (the rebuild's largest serial part
      // otherwise: ~70 bytes per pair).
      for (int r = t; r < n_threads; r += team)
        start_pair_arrays(n_owned * r / n_threads, n_owned * (r + 1) / n_threads);
    }
  }
  if (n_threads == 1) {
    resize_pair_arrays();
    start_pair_arrays(0, n_owned);
  }
  x_at_build_.assign(p.x.begin(), p.x.begin() + n_owned);
  ++rebuilds_;
}

// Sized to the pairs found; resize leaves the elements that were there already as they are
// (start_pair_arrays sets them), so no serial pass over the arrays.
void NeighborList::resize_pair_arrays() {
  spring_.resize(partner_.size());
  rest_.resize(keeps_rest_ ? partner_.size() : 0);
  touching_.resize(partner_.size());
  owner_.resize(partner_.size());
}

// The pairs of owned particles [i0, i1): no history, not touching, their owner.
void NeighborList::start_pair_arrays(std::size_t i0, std::size_t i1) {
  const std::uint32_t k0 = first_[i0], k1 = first_[i1];
  std::fill(spring_.begin() + k0, spring_.begin() + k1, Vec3{});
  if (keeps_rest_) std::fill(rest_.begin() + k0, rest_.begin() + k1, HistoryRest{});
  std::fill(touching_.begin() + k0, touching_.begin() + k1, std::uint8_t{0});
  for (std::size_t i = i0; i < i1; ++i)
    std::fill(owner_.begin() + first_[i], owner_.begin() + first_[i + 1], static_cast<std::uint32_t>(i));
}

namespace {

// The bits of c spread to every third bit (bit k to bit 3k), for 21 bits.
std::uint64_t spread_bits(std::uint64_t c) {
  c &= 0x1fffff;
  c = (c | c << 32) & 0x1f00000000ffffULL;
  c = (c | c << 16) & 0x1f0000ff0000ffULL;
  c = (c | c << 8) & 0x100f00f00f00f00fULL;
  c = (c | c << 4) & 0x10c30c30c30c30c3ULL;
  c = (c | c << 2) & 0x1249249249249249ULL;
  return c;
}

}  // namespace

std::uint64_t NeighborList::morton_key(std::uint32_t cx, std::uint32_t cy, std::uint32_t cz) {
  return spread_bits(cx) | spread_bits(cy) << 1 | spread_bits(cz) << 2;
}

std::vector<std::uint32_t> NeighborList::spatial_order(const Particles& p, const Vec3& lo, const Vec3& hi,
                                                       double cell_size) {
  int nc[3];
  const Vec3 box = hi - lo;
  for (int d = 0; d < 3; ++d) nc[d] = std::max(1, static_cast<int>(box[d] / cell_size));
  auto coord = [&](double x, int d) {
    return static_cast<std::uint32_t>(std::clamp(static_cast<int>((x - lo[d]) / box[d] * nc[d]), 0, nc[d] - 1));
  };
  std::vector<std::uint64_t> key(p.n_owned);
  for (std::size_t i = 0; i < p.n_owned; ++i) {
    const Vec3& x = p.x[i];
    key[i] = morton_key(coord(x.x, 0), coord(x.y, 1), coord(x.z, 2));
  }
  // Keys lie below 8^b for the b bits of the largest cell index. Where that range is at most a
  // few slots per particle (a box of similar sides), a counting sort (stable: within a cell the
  // present order) is linear; the comparison sort, kept for elongated boxes, gives the same order.
  const std::uint32_t largest = static_cast<std::uint32_t>(std::max({nc[0], nc[1], nc[2]}) - 1);
  const int bits = largest == 0 ? 0 : 32 - __builtin_clz(largest);
  const std::uint64_t slots = std::uint64_t{1} << (3 * bits);
  std::vector<std::uint32_t> order(p.n_owned);
  if (slots <= 4 * p.n_owned + 64) {
    std::vector<std::uint32_t> start(slots + 1, 0);
    for (std::uint64_t k : key) ++start[k + 1];
    for (std::uint64_t c = 0; c < slots; ++c) start[c + 1] += start[c];
    for (std::size_t i = 0; i < p.n_owned; ++i) order[start[key[i]]++] = static_cast<std::uint32_t>(i);
  } else {
    for (std::size_t i = 0; i < p.n_owned; ++i) order[i] = static_cast<std::uint32_t>(i);
    std::stable_sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) { return key[a] < key[b]; });
  }
  return order;
}

namespace {

// max over [0, n) of |x - b - M b|^2, x and b as packed xyz triples. Checked before every step
// (3 % of SS4096's step as a scalar loop): compiled for AVX-512 and AVX2 as well, picked at run
// time (target_clones; the max does not depend on the order, so every clone gives the same bits).
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
[[gnu::target_clones("avx512f", "avx2", "default")]]
#endif
double max_nonaffine_squared(const double* __restrict x, const double* __restrict b, std::size_t n,
                             const double (&M)[3][3]) {
  const double m00 = M[0][0], m01 = M[0][1], m02 = M[0][2], m10 = M[1][0], m11 = M[1][1], m12 = M[1][2],
               m20 = M[2][0], m21 = M[2][1], m22 = M[2][2];
  double m2 = 0;
#pragma omp simd reduction(max : m2)
  for (std::size_t i = 0; i < n; ++i) {
    const double bx = b[3 * i], by = b[3 * i + 1], bz = b[3 * i + 2];
    const double dx = x[3 * i] - bx - (m00 * bx + m01 * by + m02 * bz);
    const double dy = x[3 * i + 1] - by - (m10 * bx + m11 * by + m12 * bz);
    const double dz = x[3 * i + 2] - bz - (m20 * bx + m21 * by + m22 * bz);
    m2 = std::max(m2, dx * dx + dy * dy + dz * dz);
  }
  return m2;
}

}  // namespace

double NeighborList::max_nonaffine_displacement(const Particles& p, const Mat3& M) const {
  static_assert(sizeof(Vec3) == 3 * sizeof(double), "positions are read as packed triples");
  const double* x = reinterpret_cast<const double*>(p.x.data());  // no member access: may be empty
  const double* b = reinterpret_cast<const double*>(x_at_build_.data());
  const std::size_t n = x_at_build_.size();
  double m2 = 0;
#pragma omp parallel reduction(max : m2)
  {
    const auto [i0, i1] = this_thread_range(n);
    if (i1 > i0) m2 = max_nonaffine_squared(x + 3 * i0, b + 3 * i0, i1 - i0, M.m);
  }
  return std::sqrt(m2);
}

std::vector<std::uint8_t> NeighborList::ghosts_in_pairs(std::size_t n_owned, std::size_t n_ghosts) const {
  std::vector<std::uint8_t> used(n_ghosts, 0);
  for (std::uint32_t j : partner_)
    if (j >= n_owned) used[j - n_owned] = 1;
  return used;
}

void NeighborList::renumber_ghost_partners(std::size_t n_owned, const std::vector<std::uint32_t>& slot) {
  for (std::uint32_t& j : partner_)
    if (j >= n_owned) j = slot[j - n_owned];
}

// A history is stored with the particle of lower id, as seen from it (Particles::history_store),
// whichever of the two the list holds the pair at: the store does not depend on the order of
// the particles in memory, and travels with that particle to its next rank. The tangential
// spring is odd under exchanging the two particles (it integrates the relative tangential
// velocity); the rolling and torsion springs and the largest overlap are even.
namespace {
ContactHistory seen_from_partner(ContactHistory h) {
  h.tangential_spring = -1.0 * h.tangential_spring;
  return h;
}
}  // namespace

// The active pairs (in contact, not fresh) with the particle that keeps each (the lower id), in
// pair order, and each keeper's count; written in keeper order, within a keeper in pair order.
// With several threads each lists and counts the pairs of its range of owned particles; a
// keeper's slots then go to the ranges in range order, i.e. again in pair order: the same store
// for any number of threads. (SS4096 on two threads: the stash was the largest serial part of
// the rebuild.)
void NeighborList::stash_histories(Particles& p) const {
  const std::size_t n_listed = first_.empty() ? 0 : std::min(p.n_owned, first_.size() - 1);
  const std::size_t n = p.n_owned;
  const int n_threads = std::max(1, std::min(omp_threads(), static_cast<int>(n / kThreadGrain)));
  stash_kept_.resize(n_threads);
  stash_slot_.resize(n_threads);
  stash_total_.assign(n, 0);
  std::vector<std::size_t> block_start(n_threads + 1, 0);
  p.history_first.assign(n + 1, 0);
  auto keeper_of = [&](std::size_t i, std::uint32_t k) {
    const std::uint32_t j = partner_[k];
    return p.id[j] < p.id[i] ? j : static_cast<std::uint32_t>(i);
  };
#pragma omp parallel num_threads(n_threads)
  {
    const int t = omp_thread_id(), team = omp_team_size();
    // 1. List and count the active pairs of each range.
    for (int r = t; r < n_threads; r += team) {
      const auto [i0, i1] = even_range(n_listed, r, n_threads);
      std::vector<Kept>& kept = stash_kept_[r];
      std::vector<std::uint32_t>& slot = stash_slot_[r];
      kept.clear();
      slot.assign(n, 0);
      for (std::size_t i = i0; i < i1; ++i)
        for (std::uint32_t k = first_[i]; k < first_[i + 1]; ++k) {
          if (!touching_[k] || history(k).is_fresh()) continue;
          const std::uint32_t keeper = keeper_of(i, k);
          kept.push_back({keeper, k});
          ++slot[keeper];
        }
    }
#pragma omp barrier
    // 2. Per keeper: each range's first slot relative to the keeper's (ranges in order), and the
    // keeper's total; per block of keepers, its total.
    for (int b = t; b < n_threads; b += team) {
      const auto [k0, k1] = even_range(n, b, n_threads);
      std::size_t block = 0;
      for (std::size_t keeper = k0; keeper < k1; ++keeper) {
        std::uint32_t before = 0;
        for (int r = 0; r < n_threads; ++r) {
          const std::uint32_t c = stash_slot_[r][keeper];
          stash_slot_[r][keeper] = before;
          before += c;
        }
        stash_total_[keeper] = before;
        block += before;
      }
      block_start[b + 1] = block;
    }
#pragma omp barrier
#pragma omp single
    {
      for (int b = 0; b < n_threads; ++b) block_start[b + 1] += block_start[b];
      reserve_with_headroom(p.history_store, block_start[n_threads]);
      p.history_store.resize(block_start[n_threads]);
    }
    // 3. The keepers' first slots, and each range's slots made absolute.
    for (int b = t; b < n_threads; b += team) {
      const auto [k0, k1] = even_range(n, b, n_threads);
      std::uint32_t at = static_cast<std::uint32_t>(block_start[b]);
      for (std::size_t keeper = k0; keeper < k1; ++keeper) {
        for (int r = 0; r < n_threads; ++r) stash_slot_[r][keeper] += at;
        at += stash_total_[keeper];
        p.history_first[keeper + 1] = at;
      }
    }
#pragma omp barrier
    // 4. Each range writes its pairs into its slots.
    for (int r = t; r < n_threads; r += team) {
      std::vector<std::uint32_t>& slot = stash_slot_[r];
      for (const Kept& e : stash_kept_[r]) {
        const std::uint32_t i = owner_[e.pair], j = partner_[e.pair];
        p.history_store[slot[e.keeper]++] = e.keeper == i ? StoredHistory{p.id[j], history(e.pair)}
                                                          : StoredHistory{p.id[i], seen_from_partner(history(e.pair))};
      }
    }
  }
}

// Each thread restores the pairs of its range of particles (a pair belongs to its owner i); the
// history of a pair listed at the particle of higher id lies with its partner (owned: only ghost
// partners follow the id rule).
void NeighborList::restore_histories(const Particles& p) {
  if (p.history_first.size() != p.n_owned + 1) return;  // nothing stashed
  const std::uint32_t* stored_first = p.history_first.data();
  const StoredHistory* store = p.history_store.data();
  const std::int64_t* id = p.id.data();
#pragma omp parallel
  {
    const auto [i0, i1] = this_thread_range(p.n_owned);
    for (std::size_t i = i0; i < i1; ++i) {
      const std::int64_t id_i = id[i];
      for (std::uint32_t k = first_[i]; k < first_[i + 1]; ++k) {
        const std::uint32_t j = partner_[k];
        const std::int64_t id_j = id[j];
        const bool kept_here = id_i < id_j;
        const std::size_t keeper = kept_here ? i : j;
        const std::int64_t other = kept_here ? id_j : id_i;
        for (std::uint32_t h = stored_first[keeper]; h < stored_first[keeper + 1]; ++h)
          if (store[h].partner == other) {
            set_history(k, kept_here ? store[h].history : seen_from_partner(store[h].history));
            touching_[k] = 1;
            break;
          }
      }
    }
  }
}

void NeighborList::build_incidence(std::size_t n_particles) {
  inc_first_.assign(n_particles + 1, 0);
  const std::size_t n_owned = first_.size() - 1;
  for (std::size_t i = 0; i < n_owned; ++i) {
    inc_first_[i + 1] += first_[i + 1] - first_[i];
    for (std::uint32_t k = first_[i]; k < first_[i + 1]; ++k) ++inc_first_[partner_[k] + 1];
  }
  for (std::size_t a = 0; a < n_particles; ++a) inc_first_[a + 1] += inc_first_[a];
  inc_.resize(inc_first_[n_particles]);
  std::vector<std::uint32_t> fill(inc_first_.begin(), inc_first_.end() - 1);
  for (std::size_t i = 0; i < n_owned; ++i)
    for (std::uint32_t k = first_[i]; k < first_[i + 1]; ++k) {
      inc_[fill[i]++] = 2 * k;
      inc_[fill[partner_[k]]++] = 2 * k + 1;
    }
}

}  // namespace rheodem
