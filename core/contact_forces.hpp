#pragma once
// The pair force kernel, compiled once per contact law (see contact/contact_law.hpp).
//
// Two passes over each block of owned particles:
//  1. every listed pair: distance test, touching flag, history of a broken contact cleared;
//     the pairs in contact are appended to a short list. This pass has no data-dependent
//     branch: about a third of the listed pairs are not in contact, in no predictable order,
//     and a mispredicted branch there used to cost more than the whole distance test.
//  2. the contacts of that list through the contact law, two at a time where the law allows
//     it (ContactLaw::lanes): the law's long chain of dependent sqrt, division and products
//     then serves two contacts, which is what bounds this kernel (latency, not instruction
//     count). A contact's result does not depend on which contact shares its lanes.
//
// Determinism: every particle receives its pair forces in increasing pair order, whatever the
// number of threads, so the result is bitwise identical for any OMP_NUM_THREADS.
//  - One thread (direct): each contact's force is added at once to i and j, in pair order.
//  - Several threads (chunked): the owned blocks are split into one contiguous chunk per thread
//    (ThreadChunks). A particle that only one chunk's pairs touch (nearly all of them: the
//    particles are in spatial order) receives its forces directly from that chunk's thread, in
//    pair order. A particle touched by several chunks (near a chunk boundary, or a ghost seen
//    from two chunks) is shared: each chunk lists its contributions to it, in pair order, and
//    after a barrier they are added chunk after chunk, i.e. again in increasing pair order.
//    Subtracting f and adding -f round the same, so a listed -f is bitwise the direct f[j] -= f.
//  - Kept pair forces (observers that read every contact's force): each pair force is stored,
//    then every particle gathers its pair forces in increasing pair order.
#include <algorithm>
#include <cstdint>
#include <vector>

#include "contact/contact_law.hpp"
#include "contact/contact_parameters.hpp"
#include "core/neighbor_list.hpp"
#include "core/particles.hpp"
#include "core/threads.hpp"


namespace rheodem {

// Per-owned-particle sums made by the kernel on request (pairs counted at their owner i).
struct ContactSums {
  std::vector<Mat3> virial;       // sum over i's pairs of r_ij (x) f_ij, r_ij = x_i - x_j
  std::vector<int> contacts;      // number of i's pairs in contact
  std::vector<int> ghost_contacts;  // contacts whose partner is a ghost
  bool wanted = false;
  void resize(std::size_t n) { virial.assign(n, Mat3{}); contacts.assign(n, 0); ghost_contacts.assign(n, 0); }
};

// One force or torque contribution to a shared particle, listed by a chunk's thread.
struct SharedContribution {
  std::uint32_t target;
  Vec3 force, torque;
};

// The chunked threaded path's plan. Chunk c is the owned particles static_range(n_owned, c,
// n_chunks): the integrator's split of the owned particles (this_thread_range), so that one
// thread writes each owned particle's state in the integrator and in this kernel. Each ghost
// gets a writer thread too (GhostWriters: the first chunk whose pairs read it), which refreshes
// it, resets its force and adds its shared contributions; then a cache line moves between cores
// only where another thread has to read it (docs/design.md, "Threads and cache lines").
// Redone after every pair-list build (or change of thread count); costs one pass over the pairs.
struct ThreadChunks {
  // Per particle (owned, ghosts): 0 if one chunk touches it, else 1 + the thread that writes it.
  std::vector<std::uint16_t> shared;
  GhostWriters ghost_writers;  // per ghost: the chunk that writes it
  // listed[c][d]: chunk c's contributions to the shared particles that thread d writes, in pair order.
  std::vector<std::vector<std::vector<SharedContribution>>> listed;
  std::size_t planned_build = 0;  // NeighborList::n_rebuilds() of the plan (0: none yet)
  std::size_t planned_particles = 0;
  int planned_threads = 0;

  int n_chunks() const { return planned_threads; }
  // Owned particles [first, second) of chunk c.
  std::pair<std::size_t, std::size_t> owned_range(std::size_t n_owned, int c) const {
    return static_range(n_owned, c, planned_threads);
  }
  bool planned(const NeighborList& nl, std::size_t n_particles, int n_threads) const {
    return planned_build == nl.n_rebuilds() && planned_particles == n_particles && planned_threads == n_threads;
  }
  void plan(const NeighborList& nl, std::size_t n_particles, int n_threads) {
    if (planned(nl, n_particles, n_threads)) return;
    const std::size_t n_owned = nl.n_owned();
    std::vector<int> home(n_particles, -1);
    std::vector<std::uint8_t> several(n_particles, 0);
    auto touch = [&](std::size_t a, int c) {
      if (home[a] < 0) home[a] = c;
      else if (home[a] != c) several[a] = 1;
    };
    for (int c = 0; c < n_threads; ++c) {
      const auto [i0, i1] = static_range(n_owned, c, n_threads);
      for (std::size_t i = i0; i < i1; ++i)
        for (std::uint32_t k = nl.first(i); k < nl.first(i + 1); ++k) {
          touch(i, c);
          touch(nl.partner(k), c);
        }
    }
    // A ghost that no pair reads (none after Halo::prune) goes to the static split.
    const std::size_t n_ghosts = n_particles - n_owned;
    ghost_writers.n_threads = n_threads;
    ghost_writers.thread.resize(n_ghosts);
    for (int c = 0; c < n_threads; ++c) {
      const auto [g0, g1] = static_range(n_ghosts, c, n_threads);
      for (std::size_t g = g0; g < g1; ++g) {
        const int h = home[n_owned + g];
        ghost_writers.thread[g] = static_cast<std::uint16_t>(h >= 0 ? h : c);
      }
    }
    shared.assign(n_particles, 0);
    for (int c = 0; c < n_threads; ++c) {
      const auto [i0, i1] = static_range(n_owned, c, n_threads);
      for (std::size_t i = i0; i < i1; ++i)
        if (several[i]) shared[i] = static_cast<std::uint16_t>(1 + c);
    }
    for (std::size_t g = 0; g < n_ghosts; ++g)
      if (several[n_owned + g]) shared[n_owned + g] = static_cast<std::uint16_t>(1 + ghost_writers.thread[g]);
    listed.resize(n_threads);
    for (auto& to : listed) to.resize(n_threads);
    planned_build = nl.n_rebuilds();
    planned_particles = n_particles;
    planned_threads = n_threads;
  }
};

// What the kernel keeps between evaluations.
//  - force: with `keep`, every listed pair's force (zero for pairs not in contact) is stored and
//    gathered (bitwise the same forces, see above), so that observers such as coarse graining can
//    read each contact's force exactly as the step applied it; other evaluations do not store.
//  - chunks: the plan of the chunked threaded path.
struct KernelBuffers {
  std::vector<PairForce> force;
  bool keep = false;
  ThreadChunks chunks;
};

template <class Law>
class ContactForceKernel {
 public:
  void operator()(Particles& p, NeighborList& nl, const ContactParams& cp, double dt,
                  ContactSums& sums, KernelBuffers& buffers) const {
    if (sums.wanted) sums.resize(p.n_owned);
    const int n_threads = omp_threads();
    const Mode mode = buffers.keep ? Mode::stored : (n_threads == 1 ? Mode::direct : Mode::chunked);
    if (mode == Mode::stored) buffers.force.resize(nl.n_pairs());
    if (mode == Mode::chunked) buffers.chunks.plan(nl, p.size(), n_threads);
    // The mode and the sums flag are fixed for a whole evaluation: each combination gets its
    // own pair loop, with no per-pair tests of them.
    const typename Law::Prepared law(cp);
    if (scratch_.size() < static_cast<std::size_t>(n_threads)) scratch_.resize(n_threads);
    auto run = [&]<bool want_sums>() {
      switch (mode) {
        case Mode::direct: pair_loop<Mode::direct, want_sums>(p, nl, law, dt, sums, buffers, scratch_); break;
        case Mode::chunked: pair_loop<Mode::chunked, want_sums>(p, nl, law, dt, sums, buffers, scratch_); break;
        case Mode::stored:
          pair_loop<Mode::stored, want_sums>(p, nl, law, dt, sums, buffers, scratch_);
          gather(p, nl, buffers);
          break;
      }
    };
    if (sums.wanted) run.template operator()<true>();
    else run.template operator()<false>();
  }

 private:
  // How pair forces reach the particles (see the top of this file).
  enum class Mode { direct, chunked, stored };
  using Prepared = typename Law::Prepared;
  // One contact per evaluation, or two in lanes.
  using Real = std::conditional_t<Law::lanes, Lanes, double>;
  static constexpr int kWidth = LaneTypes<Real>::width;
  // Owned particles per block: the contact list of a block (about 100 entries) stays in L1.
  static constexpr std::size_t kBlock = 32;

  using Started = typename Law::template Started<Real>;  // a contact between the law's two stages

  // A pair that pass 1 found in contact.
  struct Contact {
    Vec3 rij;   // x_i - x_j
    double d2;  // |rij|^2
    std::uint32_t i, j, k;  // owner, partner, pair
  };

  // The particle and pair arrays the passes use. Raw __restrict pointers: the byte-sized
  // touching flags may alias anything, and would otherwise make the compiler reload every
  // vector's data pointer after each store.
  struct Arrays {
    const Vec3* __restrict x;
    const Vec3* __restrict v;
    const Vec3* __restrict w;
    const double* __restrict radius;
    const double* __restrict mass;
    Vec3* __restrict f;
    Vec3* __restrict t;
    const std::uint32_t* __restrict first;
    const std::uint32_t* __restrict partner;
    Vec3* __restrict spring;        // tangential spring per pair
    HistoryRest* __restrict rest;   // the other history parts per pair
    std::uint8_t* __restrict touching;
    PairForce* __restrict stored;          // stored mode: the force of every listed pair
    const std::uint16_t* __restrict shared;  // chunked mode: particles several chunks touch (ThreadChunks)
    std::size_t n_owned;
  };

  // Per-thread scratch, grown to the largest block and kept between evaluations (scratch_, one
  // cache line apart). `listed` is the chunk's lists of contributions to shared particles, one
  // per writing thread (chunked mode), swapped in from ThreadChunks::listed while the chunk runs:
  // those vectors sit side by side, and appending to them in place would bounce their shared
  // cache line between the cores at every append.
  struct alignas(64) Scratch {  // threads' scratches on separate cache lines
    std::vector<Contact> list;
    std::vector<Started> started;
    std::vector<std::vector<SharedContribution>> listed;
  };

  // The blocks of owned particles [i_begin, i_end) through both passes. On x86-64 builds
  // without AVX this is compiled twice: as is (SSE2), and with the VEX encoding of the same
  // instructions, taken when the processor
  // has AVX. The three-operand form saves the register copies that SSE2's two-operand form needs
  // (a fifth of this loop's instructions): about 6% of the kernel's time. Same operations, so
  // bitwise the same results (no FMA: that would change the rounding).
  template <Mode mode, bool want_sums>
  RHEODEM_INLINE static void blocks(const Arrays& a, const Prepared& law, double dt, ContactSums& sums,
                                    std::size_t i_begin, std::size_t i_end, Scratch& scratch) {
    for (std::size_t i0 = i_begin; i0 < i_end; i0 += kBlock)
      block<mode, want_sums>(a, law, dt, sums, i0, std::min(i_end, i0 + kBlock), scratch);
  }
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__AVX__)
  template <Mode mode, bool want_sums>
  [[gnu::target("avx")]] static void blocks_avx(const Arrays& a, const Prepared& law, double dt, ContactSums& sums,
                                                std::size_t i_begin, std::size_t i_end, Scratch& scratch) {
    blocks<mode, want_sums>(a, law, dt, sums, i_begin, i_end, scratch);
  }
  template <Mode mode, bool want_sums>
  static void run_blocks(const Arrays& a, const Prepared& law, double dt, ContactSums& sums, std::size_t i_begin,
                         std::size_t i_end, Scratch& scratch) {
    static const bool avx = __builtin_cpu_supports("avx");
    if (avx) blocks_avx<mode, want_sums>(a, law, dt, sums, i_begin, i_end, scratch);
    else blocks<mode, want_sums>(a, law, dt, sums, i_begin, i_end, scratch);
  }
#else
  template <Mode mode, bool want_sums>
  static void run_blocks(const Arrays& a, const Prepared& law, double dt, ContactSums& sums, std::size_t i_begin,
                         std::size_t i_end, Scratch& scratch) {
    blocks<mode, want_sums>(a, law, dt, sums, i_begin, i_end, scratch);
  }
#endif

  // want_sums: per-particle virial and contact counts.
  template <Mode mode, bool want_sums>
  static void pair_loop(Particles& p, NeighborList& nl, const Prepared& law_params, double dt, ContactSums& sums,
                        KernelBuffers& buffers, std::vector<Scratch>& scratch_of_thread) {
    // A local copy: the compiler can keep the constants in registers, where a reference
    // would have to be re-read after every store that might alias it.
    const Prepared law = law_params;
    ThreadChunks& chunks = buffers.chunks;
    const Arrays a{p.x.data(), p.v.data(), p.w.data(), p.radius.data(), p.mass.data(),
                   p.f.data(), p.t.data(), nl.first_data(), nl.partner_data(), nl.spring_data(), nl.rest_data(),
                   nl.touching_data(), buffers.force.data(), chunks.shared.data(), p.n_owned};
    if constexpr (mode == Mode::direct) {
      Scratch& scratch = scratch_of_thread[0];
      run_blocks<mode, want_sums>(a, law, dt, sums, 0, a.n_owned, scratch);
    } else if constexpr (mode == Mode::chunked) {
      const int n_chunks = chunks.n_chunks();
#pragma omp parallel
      {
        // Normally one chunk per thread; a smaller team than planned takes several each.
        const int me = omp_thread_id(), team = omp_team_size();
        Scratch& scratch = scratch_of_thread[me];
        for (int c = me; c < n_chunks; c += team) {
          scratch.listed.swap(chunks.listed[c]);  // its storage, kept from the last evaluation
          // Other threads read these lines last evaluation: take them back before the pair loop
          // appends to them (claim_for_writing).
          for (auto& to : scratch.listed) {
            claim_for_writing(to.data(), to.data() + to.size());
            to.clear();
          }
          const auto [i0, i1] = chunks.owned_range(a.n_owned, c);
          run_blocks<mode, want_sums>(a, law, dt, sums, i0, i1, scratch);
          scratch.listed.swap(chunks.listed[c]);
        }
#pragma omp barrier
        // The listed contributions, chunk after chunk, each added by the thread that writes
        // its particle (its owned range, its ghosts in ghost_writers), so their lines stay in
        // its cache. (A smaller team than planned: thread me takes writers me, me + team, ...)
        for (int d = me; d < n_chunks; d += team)
          for (int c = 0; c < n_chunks; ++c)
            for (const SharedContribution& s : chunks.listed[c][d]) {
              a.f[s.target] += s.force;
              a.t[s.target] += s.torque;
            }
      }
    } else {
#pragma omp parallel
      {
        Scratch& scratch = scratch_of_thread[omp_thread_id()];
        const std::size_t n_blocks = (a.n_owned + kBlock - 1) / kBlock;
#pragma omp for schedule(dynamic, 2)
        for (std::size_t b = 0; b < n_blocks; ++b)
          block<mode, want_sums>(a, law, dt, sums, b * kBlock, std::min(a.n_owned, (b + 1) * kBlock), scratch);
      }
    }
  }

  // Both passes over the block of owned particles [i0, i1).
  template <Mode mode, bool want_sums>
  RHEODEM_INLINE static void block(const Arrays& a, const Prepared& law, double dt, ContactSums& sums,
                                   std::size_t i0, std::size_t i1, Scratch& scratch) {
    const std::size_t n_pairs = a.first[i1] - a.first[i0];
    if (scratch.list.size() < n_pairs) scratch.list.resize(n_pairs);
    const std::uint32_t n_contacts = find_contacts<mode>(a, i0, i1, scratch.list.data());
    evaluate_contacts<mode, want_sums>(a, law, dt, sums, scratch.list.data(), n_contacts, scratch);
  }

  // Pass 1 over the pairs of owned particles [i0, i1): returns how many are in contact, listed
  // in pair order in `found`.
  template <Mode mode>
  RHEODEM_INLINE static std::uint32_t find_contacts(const Arrays& a, std::size_t i0, std::size_t i1,
                                                    Contact* __restrict found) {
    // Local copies: __restrict is not honoured on struct members, and without it every
    // pointer would be reloaded after each store to the byte-sized touching flags.
    const Vec3* __restrict x = a.x;
    const double* __restrict radius = a.radius;
    const std::uint32_t* __restrict first = a.first;
    const std::uint32_t* __restrict partner = a.partner;
    std::uint8_t* __restrict touching = a.touching;
    Vec3* __restrict spring = a.spring;
    HistoryRest* __restrict rest = a.rest;
    PairForce* __restrict stored = a.stored;
    std::uint32_t n = 0;
    for (std::size_t i = i0; i < i1; ++i) {
      const Vec3 xi = x[i];
      const double ri = radius[i];
      const std::uint32_t k_end = first[i + 1];
      for (std::uint32_t k = first[i]; k < k_end; ++k) {
        const std::uint32_t j = partner[k];
        const Vec3 rij = xi - x[j];
        const double d2 = norm2(rij);
        const double rsum = ri + radius[j];
        const std::uint32_t in_contact = !(d2 >= rsum * rsum);
        const std::uint32_t was_touching = touching[k];
        // Branch-free append: always written, kept only if in contact. (Field by field: GCC
        // assembles aggregates on the stack and copies them with wider loads than the stores,
        // which stalls store forwarding.)
        Contact& entry = found[n];
        entry.rij.x = rij.x;
        entry.rij.y = rij.y;
        entry.rij.z = rij.z;
        entry.d2 = d2;
        entry.i = static_cast<std::uint32_t>(i);
        entry.j = j;
        entry.k = k;
        n += in_contact;
        // Contacts made or broken are rare, so this branch is well predicted (a test of
        // `was && !in` would branch on the unpredictable flag itself). A broken contact
        // forgets its history.
        if (was_touching != in_contact) {
          touching[k] = static_cast<std::uint8_t>(in_contact);
          if (!in_contact) {
            spring[k] = {};
            rest[k] = {};
          }
        }
        if constexpr (mode == Mode::stored) stored[k] = PairForce{};  // contacts overwrite it in pass 2
      }
    }
    return n;
  }

  // The fields of ContactHistory that lane-capable parts use, for two contacts.
  struct LaneHistory {
    VecOf<Real> tangential_spring;
  };
  // The law's input for the contacts of lanes 0 and 1 (one contact: A alone).
  RHEODEM_INLINE static ContactInputT<Real> contact_input(const Arrays& a, const Contact& A, const Contact& B,
                                                          double dt) {
    using R = Real;
    const Vec3* __restrict v = a.v;
    const Vec3* __restrict w = a.w;
    const double* __restrict radius = a.radius;
    const double* __restrict mass = a.mass;
    const VecOf<R> rij = pack<R>(A.rij, B.rij);
    const R d2 = pack<R>(A.d2, B.d2);
    // 1/|r| as |r| (1/|r|^2): the sqrt and the division run in parallel, not in series.
    const R dist = square_root(d2);
    const R inv_d2 = 1.0 / d2;
    ContactInputT<R> in;
    in.n = (dist * inv_d2) * rij;
    in.r_i = pack<R>(radius[A.i], radius[B.i]);
    in.r_j = pack<R>(radius[A.j], radius[B.j]);
    in.overlap = (in.r_i + in.r_j) - dist;
    in.v_rel = pack<R>(v[A.i], v[B.i]) - pack<R>(v[A.j], v[B.j]);
    in.w_i = pack<R>(w[A.i], w[B.i]);
    in.w_j = pack<R>(w[A.j], w[B.j]);
    const R m_i = pack<R>(mass[A.i], mass[B.i]), m_j = pack<R>(mass[A.j], mass[B.j]);
    in.m_eff = m_i * m_j / (m_i + m_j);
    in.dt = dt;
    return in;
  }

  // Adds one contact's force to i and j (direct; chunked, unless shared: then listed) or stores
  // it (stored), and adds its sums.
  template <Mode mode, bool want_sums>
  RHEODEM_INLINE static void add_contact(const Arrays& a, ContactSums& sums, Scratch& scratch, const Contact& e,
                                         const Vec3& force, const Vec3& torque_i, const Vec3& torque_j) {
    Vec3* __restrict f = a.f;
    Vec3* __restrict t = a.t;
    if constexpr (mode == Mode::direct) {
      f[e.i] += force;
      t[e.i] += torque_i;
      f[e.j] -= force;
      t[e.j] += torque_j;
    } else if constexpr (mode == Mode::chunked) {
      if (const std::uint16_t to = a.shared[e.i]) {
        scratch.listed[to - 1].push_back({e.i, force, torque_i});
      } else {
        f[e.i] += force;
        t[e.i] += torque_i;
      }
      if (const std::uint16_t to = a.shared[e.j]) {
        scratch.listed[to - 1].push_back({e.j, -force, torque_j});
      } else {
        f[e.j] -= force;
        t[e.j] += torque_j;
      }
    } else {
      a.stored[e.k] = {force, torque_i, torque_j};
    }
    if constexpr (want_sums) {
      add_outer(sums.virial[e.i], e.rij, force);
      ++sums.contacts[e.i];
      if (e.j >= a.n_owned) ++sums.ghost_contacts[e.i];
    }
  }

  // Pass 2: the listed contacts through the law, kWidth at a time. A last lane without a
  // contact repeats the previous one; its results are dropped.
  template <Mode mode, bool want_sums>
  RHEODEM_INLINE static void evaluate_contacts(const Arrays& a, const Prepared& law, double dt,
                                               ContactSums& sums, const Contact* __restrict found,
                                               std::uint32_t n_contacts, Scratch& scratch) {
    std::vector<Started>& started = scratch.started;
    Vec3* __restrict spring = a.spring;
    if constexpr (kWidth == 1) {
      HistoryRest* __restrict rest = a.rest;
      for (std::uint32_t c = 0; c < n_contacts; ++c) {
        const Contact& A = found[c];
        ContactHistory h = joined(spring[A.k], rest[A.k]);
        const PairForce pf = Law::evaluate(contact_input(a, A, A, dt), h, law);
        spring[A.k] = h.tangential_spring;
        rest[A.k] = rest_of(h);
        add_contact<mode, want_sums>(a, sums, scratch, A, pf.force, pf.torque_i, pf.torque_j);
      }
    } else {
      // Two loops: start() for all the block's contacts, then finish() (see ContactLaw::start).
      const std::uint32_t n_groups = (n_contacts + kWidth - 1) / kWidth;
      if (started.size() < n_groups) started.resize(n_groups);
      Started* __restrict s = started.data();
      for (std::uint32_t q = 0; q < n_groups; ++q) {
        const std::uint32_t c = q * kWidth;
        const Contact& A = found[c];
        const Contact& B = found[c + 1 < n_contacts ? c + 1 : c];
        LaneHistory h;
        if constexpr (Law::has_tangential)
          h.tangential_spring = pack<Real>(spring[A.k], spring[B.k]);
        s[q] = Law::start(contact_input(a, A, B, dt), h, law);
      }
      for (std::uint32_t q = 0; q < n_groups; ++q) {
        const std::uint32_t c = q * kWidth;
        const bool has_b = c + 1 < n_contacts;
        const Contact& A = found[c];
        const Contact& B = found[has_b ? c + 1 : c];
        LaneHistory h;  // finish() stores the new spring in it (lane-capable laws change only that)
        const PairForceT<Real> pf = Law::finish(s[q], h, law);
        if constexpr (Law::has_tangential) {
          spring[A.k] = lane(h.tangential_spring, 0);
          if (has_b) spring[B.k] = lane(h.tangential_spring, 1);
        }
        add_contact<mode, want_sums>(a, sums, scratch, A, lane(pf.force, 0), lane(pf.torque_i, 0), lane(pf.torque_j, 0));
        if (has_b)
          add_contact<mode, want_sums>(a, sums, scratch, B, lane(pf.force, 1), lane(pf.torque_i, 1), lane(pf.torque_j, 1));
      }
    }
  }

  // Adds, for each particle, its pair forces in increasing pair order, as the direct path does.
  static void gather(Particles& p, const NeighborList& nl, const KernelBuffers& buffer) {
    const std::size_t n = p.size();
#pragma omp parallel for schedule(static)
    for (std::size_t a = 0; a < n; ++a) {
      Vec3 f = p.f[a], t = p.t[a];
      const std::uint32_t end = nl.incidence_first(a + 1);
      for (std::uint32_t q = nl.incidence_first(a); q < end; ++q) {
        const std::uint32_t code = nl.incidence(q);
        const PairForce& pf = buffer.force[code >> 1];
        if (code & 1u) {  // a is the partner j
          f -= pf.force;
          t += pf.torque_j;
        } else {
          f += pf.force;
          t += pf.torque_i;
        }
      }
      p.f[a] = f;
      p.t[a] = t;
    }
  }

  mutable std::vector<Scratch> scratch_;  // one per thread
};

}  // namespace rheodem
