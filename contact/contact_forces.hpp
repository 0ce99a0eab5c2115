#pragma once
// The pair force kernel, compiled once per contact law (see contact/contact_law.hpp).
//
// Two passes over each block (of owned particles; with 8 lanes, of at most 128 listed pairs):
//  1. every listed pair: distance test, touching flag, history of a broken contact cleared;
//     the pairs in contact are appended to a short list. This pass has no data-dependent
//     branch: about a third of the listed pairs are not in contact, in no predictable order,
//     and a mispredicted branch there used to cost more than the whole distance test. With 8
//     lanes it tests 8 pairs at once and compresses the touching ones into the list.
//  2. the contacts of that list through the contact law, W at a time where the law allows it
//     (ContactLaw::lanes), W = the vector width of the processor (contact/kernel_isa.hpp): the
//     partner data of W contacts fill the law's vectors (8 lanes: whole particle records
//     transposed in registers, contact/avx512_lanes.hpp), and the forces are added to the
//     particles in pair order.
//     The law is a long chain of dependent sqrt, division and products per contact; W lanes
//     serve W contacts with the same chain. A contact's result does not depend on which
//     contacts share its lanes, nor on W: every width gives the scalar law's bits.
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
#include <chrono>
#include <cmath>
#include <cstring>
#include <cstdint>
#include <numeric>
#include <vector>

#include "contact/avx512_lanes.hpp"
#include "contact/contact_law.hpp"
#include "contact/contact_parameters.hpp"
#include "contact/kernel_isa.hpp"
#include "core/neighbor_list.hpp"
#include "core/particles.hpp"
#include "core/threads.hpp"
#include "core/work_clock.hpp"


namespace rheodem {

// Per-owned-particle sums made by the kernel on request (pairs counted at their owner i), and
// their totals. The totals add the particles in blocks of kBlock (in order within a block),
// then the blocks in order; a thread's range of particles is whole blocks (kThreadGrain), so
// each thread reduces its own blocks and the totals are bitwise the same for any number of
// threads, while no thread reads another's per-particle lines.
// One owned particle's sums over its pairs in contact, in pair order: the virial r_ij (x) f_ij
// (r_ij = x_i - x_j), the contacts, and the contacts whose partner is a ghost.
struct ContactTally {
  Mat3 virial;
  int contacts = 0, ghost_contacts = 0;
  void add(const Vec3& rij, const Vec3& force, bool ghost_partner) {
    add_outer(virial, rij, force);
    ++contacts;
    if (ghost_partner) ++ghost_contacts;
  }
};

struct ContactSums {
  static constexpr std::size_t kBlock = kThreadGrain;
  // Per block of kBlock owned particles: the sum over its particles, in particle order, of their
  // ContactTally. A block is summed by the one
  // thread whose range holds it; the totals add the blocks in order, so they do not depend on
  // the number of threads.
  std::vector<Mat3> block_virial;
  std::vector<long> block_contacts, block_ghost_contacts;
  bool wanted = false;
  void resize(std::size_t n_owned) {
    const std::size_t n_blocks = (n_owned + kBlock - 1) / kBlock;
    block_virial.resize(n_blocks);
    block_contacts.resize(n_blocks);
    block_ghost_contacts.resize(n_blocks);
  }
  // Before the pair loop of owned particles [first, last): whole blocks, except that last may be
  // the end of the particles. An empty range (a thread with no particles: its first is then the
  // end, not a block start) has none.
  void zero(std::size_t first, std::size_t last) {
    if (first >= last) return;
    for (std::size_t b = first / kBlock; b * kBlock < last; ++b) {
      block_virial[b] = Mat3{};
      block_contacts[b] = block_ghost_contacts[b] = 0;
    }
  }
  // Owned particle i's sums over its contacts; the particles of a block in increasing order.
  // (A particle without contacts adds nothing: its zeros would not change the block's sums.)
  void add_particle(std::size_t i, const ContactTally& t) {
    const std::size_t b = i / kBlock;
    block_virial[b] += t.virial;
    block_contacts[b] += t.contacts;
    block_ghost_contacts[b] += t.ghost_contacts;
  }
  Mat3 total_virial() const {
    Mat3 v;
    for (const Mat3& b : block_virial) v += b;
    return v;
  }
  long total_contacts() const { return std::accumulate(block_contacts.begin(), block_contacts.end(), 0L); }
  long total_ghost_contacts() const {
    return std::accumulate(block_ghost_contacts.begin(), block_ghost_contacts.end(), 0L);
  }
};

// The contact sums of the owner whose contacts a thread's pair loop is summing: an owner's
// contacts come one after another in pair order, but may span several blocks of the loop (and
// so several ForceSinks). Added to its block's sums once the next owner starts, or when the
// thread's range ends (finish).
struct OwnerSums {
  static constexpr std::uint32_t kNone = ~std::uint32_t{0};
  std::uint32_t owner = kNone;
  ContactTally tally;
  // The running sums for owner i: those kept, if they are i's; else, the kept owner's added to
  // its block, zeros.
  void start(std::uint32_t i, ContactSums& sums) {
    if (owner == i) return;
    finish(sums);
    owner = i;
  }
  void finish(ContactSums& sums) {
    if (owner != kNone) sums.add_particle(owner, tally);
    owner = kNone;
    tally = {};
  }
};

// One force or torque contribution to a shared particle, listed by a chunk's thread.
struct SharedContribution {
  std::uint32_t target;
  Vec3 force, torque;
};
// A chunk's list of them for one writing thread, on a cache line of its own: the vector's end
// moves at every append, and two chunks' lists side by side in memory (as a plan's allocations
// come) would pass that line between the cores at every append of either.
struct alignas(64) ContributionList : std::vector<SharedContribution> {};

// The chunked threaded path's plan. Chunk c is the owned particles bounds[c] .. bounds[c + 1],
// set by balance() at each plan and published as the integrator's split of the owned particles
// (OwnedSplit, this_thread_range), so that one thread writes each owned particle's state in the
// integrator and in this kernel. The plan keeps its own bounds: what it planned (which
// particles are shared, the boundary exchange) holds for them, whatever another simulation in
// the process publishes meanwhile (the integrator's split only decides whose cache a line is
// in, never a result). Each ghost
// gets a writer thread too (GhostWriters: the first chunk whose pairs read it), which resets its
// force and adds its shared contributions, and a refresher (ghost_refreshers: the owner of its
// source), which copies the source's state into it; then a cache line moves between cores
// only where another thread has to read it (docs/contributing.md, "Threads and cache lines").
// Redone after every pair-list build (or change of thread count); costs one pass over the pairs.
struct ThreadChunks {
  // Per particle (owned, ghosts): 0 if one chunk touches it, else 1 + the thread that writes it.
  std::vector<std::uint16_t> shared;
  GhostWriters ghost_writers;  // per ghost: the chunk that writes it
  // listed[c][d]: chunk c's contributions to the shared particles that thread d writes, in pair order.
  std::vector<std::vector<ContributionList>> listed;
  // Which thread refreshes each ghost's position, velocity and spin (Halo::update): the thread
  // whose chunk owns the ghost's source (an image of one of this rank's particles), so that the
  // source's lines stay in that thread's cache and the reading chunk pulls the ghost's, which
  // lie together (the halo orders them by position); a ghost from another rank: thread 0, which
  // copies it from the message. Without the sources (a plan made inside the kernel):
  // ghost_writers. SS4096, 1 rank x 2 threads, in the slow state (330 ns core to core; builds
  // without the kick's line claims): kick and drift 0.284 -> 0.238 s, halo refresh 0.133 ->
  // 0.084 s per 6000 steps.
  GhostWriters ghost_refreshers;
  struct alignas(64) ChunkRecords {  // each chunk's own, on lines of their own
    ParticleRecords records;
    double seconds = 0;  // its thread's time in its pair loop (records, pairs) since the plan
  };
  std::vector<ChunkRecords> records;
  std::size_t planned_build = 0;  // NeighborList::n_rebuilds() of the plan (0: none yet)
  std::size_t planned_particles = 0;
  int planned_threads = 0;

  int n_chunks() const { return planned_threads; }
  std::vector<std::size_t> bounds;  // chunk c: owned particles bounds[c] .. bounds[c + 1]
  // Owned particles [first, second) of chunk c.
  std::pair<std::size_t, std::size_t> owned_range(int c) const { return {bounds[c], bounds[c + 1]}; }
  bool planned(const NeighborList& nl, std::size_t n_particles, int n_threads) const {
    return planned_build == nl.n_rebuilds() && planned_particles == n_particles && planned_threads == n_threads;
  }
  // reads[c]: the particles outside chunk c's owned range that its pairs read (owned by other
  // chunks, or ghosts), in increasing order. The 8-lane kernel's records of chunk c are its own
  // (records[c]: chunk c's particles and these), filled by its thread at the start of its pair
  // loop, those of the particles another thread writes through the boundary exchange (imports).
  std::vector<std::vector<std::uint32_t>> plan_reads(const NeighborList& nl, std::size_t n_particles,
                                                    int n_threads) const {
    std::vector<std::vector<std::uint32_t>> reads(n_threads);
    std::vector<int> seen(n_particles, -1);
    for (int c = 0; c < n_threads; ++c) {
      const auto [i0, i1] = owned_range(c);
      std::vector<std::uint32_t>& from = reads[c];
      for (std::uint32_t k = nl.first(i0); k < nl.first(i1); ++k) {
        const std::uint32_t j = nl.partner(k);
        if ((j >= i0 && j < i1) || seen[j] == c) continue;
        seen[j] = c;
        from.push_back(j);
      }
      std::sort(from.begin(), from.end());
    }
    return reads;
  }
  // The chunk whose owned range holds owned particle i.
  int chunk_of(std::size_t i) const {
    const int n = static_cast<int>(bounds.size()) - 1;
    for (int c = 0; c + 1 < n; ++c)
      if (i < bounds[c + 1]) return c;
    return n - 1;
  }

  // The balance: where the owned split (core/threads.hpp) puts its bounds for the coming pair
  // list. The time each chunk's thread spent in its pair loop under the last list, per particle,
  // gives each chunk a cost density; the new bounds cut the particles, still in nearly the same
  // (Morton) order, into ranges of equal cost, moved half way there from the old ones (one list's
  // times are noisy). Without such times (the first list, another team): the old fractions, at
  // first even. The chunks' loops take different times where their threads do not run alike,
  // e.g. when one core waits longer for the lines the other writes.
  std::vector<double> cut;  // cumulative fractions of the owned particles, 0 ... 1
  void balance(std::size_t n_owned, int n_threads) {
    OwnedSplit& split = owned_split();
    const std::size_t n_cuts = static_cast<std::size_t>(n_threads) + 1;
    bool measured = bounds.size() == n_cuts && records.size() == static_cast<std::size_t>(n_threads) &&
                    cut.size() == n_cuts;
    for (int c = 0; measured && c < n_threads; ++c) measured = records[c].seconds > 0 && bounds[c + 1] > bounds[c];
    if (cut.size() != n_cuts) {
      cut.resize(n_cuts);
      for (std::size_t t = 0; t < n_cuts; ++t) cut[t] = static_cast<double>(t) / n_threads;
    }
    if (measured) {
      // Cumulative cost at the old bounds; the particle index where it reaches t / n_threads of
      // the whole, interpolated within its chunk.
      std::vector<double> cost(n_cuts, 0.0);
      for (int c = 0; c < n_threads; ++c) cost[c + 1] = cost[c] + records[c].seconds;
      for (int t = 1; t < n_threads; ++t) {
        const double target = cost[n_threads] * t / n_threads;
        int c = 0;
        while (c + 1 < n_threads && cost[c + 1] < target) ++c;
        const double width = static_cast<double>(bounds[c + 1] - bounds[c]);
        const double at = bounds[c] + width * (target - cost[c]) / records[c].seconds;
        cut[t] = 0.5 * (cut[t] + at / static_cast<double>(bounds[n_threads]));
      }
    }
    for (auto& r : records) r.seconds = 0;
    const std::vector<double>& use = split.pinned.size() == n_cuts ? split.pinned : cut;
    bounds.assign(n_cuts, n_owned);
    bounds[0] = 0;
    for (int t = 1; t < n_threads; ++t) {
      const double grains = std::round(use[t] * static_cast<double>(n_owned) / kThreadGrain);
      const std::size_t b = static_cast<std::size_t>(std::max(0.0, grains)) * kThreadGrain;
      bounds[t] = std::clamp(b, bounds[t - 1], n_owned);
    }
    split.n = n_owned;
    split.n_threads = n_threads;
    split.bounds = bounds;
  }
  // ghost_source: Halo::ghost_sources (empty: not known).
  void plan(const NeighborList& nl, std::size_t n_particles, int n_threads,
            const std::vector<std::int64_t>& ghost_source = {}) {
    if (planned(nl, n_particles, n_threads) && (ghost_source.empty() || planned_with_sources)) return;
    const std::size_t n_owned = nl.n_owned();
    if (!planned(nl, n_particles, n_threads)) balance(n_owned, n_threads);
    std::vector<int> home(n_particles, -1);
    std::vector<std::uint8_t> several(n_particles, 0);
    auto touch = [&](std::size_t a, int c) {
      if (home[a] < 0) home[a] = c;
      else if (home[a] != c) several[a] = 1;
    };
    for (int c = 0; c < n_threads; ++c) {
      const auto [i0, i1] = owned_range(c);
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
      const auto [i0, i1] = owned_range(c);
      for (std::size_t i = i0; i < i1; ++i)
        if (several[i]) shared[i] = static_cast<std::uint16_t>(1 + c);
    }
    for (std::size_t g = 0; g < n_ghosts; ++g)
      if (several[n_owned + g]) shared[n_owned + g] = static_cast<std::uint16_t>(1 + ghost_writers.thread[g]);
    listed.resize(n_threads);
    for (auto& to : listed) to.resize(n_threads);
    records.resize(n_threads);
    planned_build = nl.n_rebuilds();
    planned_particles = n_particles;
    planned_threads = n_threads;
    planned_with_sources = ghost_source.size() == n_ghosts;
    ghost_refreshers.n_threads = n_threads;
    ghost_refreshers.thread.resize(n_ghosts);
    for (std::size_t g = 0; g < n_ghosts; ++g) {
      int t = ghost_writers.thread[g];
      if (planned_with_sources) t = ghost_source[g] >= 0 ? chunk_of(static_cast<std::size_t>(ghost_source[g])) : 0;
      ghost_refreshers.thread[g] = static_cast<std::uint16_t>(t);
    }
    plan_boundary_exchange(n_owned, n_threads, plan_reads(nl, n_particles, n_threads));
  }
  bool planned_with_sources = false;

  // The boundary exchange. imports[c][d]: the particles of reads[c] (plan_reads) that thread d
  // writes (the owned particles of chunk d, the ghosts it refreshes: ghost_refreshers), in the
  // order of reads[c]; imports[c][c], those that c writes itself, come from the particle arrays.
  // exports[d][c]: the records of imports[c][d], packed by thread d at the start of each
  // evaluation (RecordExport, streaming stores), from which chunk c fills its own. So no thread
  // reads a line of the particle arrays that another thread rewrites at every step (the kick,
  // the ghost refresh), which cost a wait on the other core for every such line at the next
  // write; as ranks exchange their halos, the data cross between the cores once a step, as the
  // whole lines of one buffer. SS4096, 1 rank x 2 threads, in the slow state (~400 ns core to
  // core, 6000 steps): the kick 0.21 -> 0.11 s, the ghost refresh 0.083 -> 0.064 s, the
  // pair-force region (now with the packing, 0.05 s, and a barrier) 0.91 -> 0.95 s; the step
  // 1.48-1.53 -> 1.37 s.
  std::vector<std::vector<std::vector<std::uint32_t>>> imports;
  std::vector<std::vector<RecordExport>> exports;  // [writer][reader]
  void plan_boundary_exchange(std::size_t n_owned, int n_threads,
                              const std::vector<std::vector<std::uint32_t>>& reads) {
    imports.assign(n_threads, std::vector<std::vector<std::uint32_t>>(n_threads));
    for (int c = 0; c < n_threads; ++c)
      for (const std::uint32_t a : reads[c]) {
        const int d = a < n_owned ? chunk_of(a) : ghost_refreshers.thread[a - n_owned];
        imports[c][d].push_back(a);
      }
    exports.resize(n_threads);
    for (auto& to : exports) to.resize(n_threads);
  }
};

// What the kernel keeps between evaluations.
//  - force: with `keep`, every listed pair's force (zero for pairs not in contact) is stored and
//    gathered (bitwise the same forces, see above), so that observers such as coarse graining can
//    read each contact's force exactly as the step applied it; other evaluations do not store.
//  - chunks: the plan of the chunked threaded path.
//  - isa: the kernel's instruction set (the widest the processor has, unless chosen).
//  - records: the 8-lane kernel's copies of the particle fields (contact/avx512_lanes.hpp).
//    The kernel fills the owned ones (one thread: each block's owners one block ahead),
//    and the ghosts' unless the caller did for this evaluation (records_filled, in the parallel
//    region that resets the ghosts' forces, saving the kernel a fork and join); records_wanted
//    says whether the last evaluation read them.
struct KernelBuffers {
  std::vector<PairForce> force;
  bool keep = false;
  ThreadChunks chunks;
  KernelIsa isa = best_kernel_isa();
  ParticleRecords records;
  bool records_filled = false, records_wanted = false;
};


// One block's contacts for the 1-, 2- and 4-lane kernels, in groups of 8 (an array of
// structures of arrays): pass 1 writes each contact's geometry and indices, which the law then
// loads as whole vectors (the partner data it fills lane by lane from the particle arrays). The
// 8-lane kernel has its own stage (PairBlockStage, contact/avx512_lanes.hpp).
struct ContactStage {
  enum Field { rx, ry, rz, d2, n_fields };  // r_ij = x_i - x_j and |r_ij|^2
  static constexpr std::size_t kGroup = 8;  // contacts per group
  static constexpr std::size_t kGroupDoubles = n_fields * kGroup;
  std::vector<double> data;
  std::vector<std::uint32_t> pair_index;  // i, j, k of contact c at 3c, 3c+1, 3c+2
  std::size_t capacity = 0;

  // Room for n contacts plus the padding of a last, partly filled group.
  void reserve(std::size_t n) {
    if (n + kGroup <= capacity) return;
    capacity = (n + kGroup + 63) / 64 * 64;
    data.assign(capacity / kGroup * kGroupDoubles, 0.0);
    pair_index.assign(3 * capacity, 0);
  }
  // Contact c's slot: its field f is at slot(c)[f * kGroup].
  double* slot(std::uint32_t c) { return data.data() + (c / kGroup) * kGroupDoubles + c % kGroup; }
  const double* slot(std::uint32_t c) const { return data.data() + (c / kGroup) * kGroupDoubles + c % kGroup; }
  static constexpr std::size_t at(Field f) { return static_cast<std::size_t>(f) * kGroup; }
  // Contact c's pair and geometry (the accessors ForceSink shares with PairBlockStage).
  std::uint32_t owner(std::uint32_t c) const { return pair_index[3 * c]; }
  std::uint32_t partner(std::uint32_t c) const { return pair_index[3 * c + 1]; }
  std::uint32_t pair(std::uint32_t c) const { return pair_index[3 * c + 2]; }
  Vec3 rij(std::uint32_t c) const {
    const double* e = slot(c);
    return {e[at(rx)], e[at(ry)], e[at(rz)]};
  }
  // Fields copied from contact `from` to contact `to` (padding).
  void copy(std::uint32_t from, std::uint32_t to, Field first, Field last) {
    const double* a = slot(from);
    double* b = slot(to);
    for (int f = first; f <= last; ++f) b[at(static_cast<Field>(f))] = a[at(static_cast<Field>(f))];
  }
};

template <class Law>
class ContactForceKernel {
 public:
  void operator()(Particles& p, NeighborList& nl, const ContactParams& cp, double dt,
                  ContactSums& sums, KernelBuffers& buffers) const {
    const int n_threads = omp_threads();
    const Mode mode = buffers.keep ? Mode::stored : (n_threads == 1 ? Mode::direct : Mode::chunked);
    if (sums.wanted) sums.resize(p.n_owned);
    if (sums.wanted && mode != Mode::chunked) sums.zero(0, p.n_owned);  // chunked: each chunk its own blocks
    if (mode == Mode::stored) buffers.force.resize(nl.n_pairs());
    if (mode == Mode::chunked) buffers.chunks.plan(nl, p.size(), n_threads);
    // The mode, the sums flag and the width are fixed for a whole evaluation: each combination
    // gets its own pair loop, with no per-pair tests of them.
    const typename Law::Prepared law(cp);
    if (scratch_.size() < static_cast<std::size_t>(n_threads)) scratch_.resize(n_threads);
    const KernelIsa isa = Law::lanes ? buffers.isa : KernelIsa::scalar;
    // The chunked path fills each chunk's own records (ThreadChunks::records) in its pair loop.
    const bool chunk_records = isa == KernelIsa::avx512 && mode == Mode::chunked;
    buffers.records_wanted = isa == KernelIsa::avx512 && !chunk_records;
    if (buffers.records_wanted) {
      buffers.records.resize(p.size());
      if (!buffers.records_filled) fill_records(p, buffers.records, p.n_owned, p.size(), n_threads);
      // Direct mode fills the owned records as it reaches them (blocks_avx512).
      if (mode == Mode::stored) fill_records(p, buffers.records, 0, p.n_owned, n_threads);
    }
    buffers.records_filled = false;
    auto run = [&]<bool want_sums>() {
      switch (mode) {
        case Mode::direct: pair_loop<Mode::direct, want_sums>(isa, p, nl, law, dt, sums, buffers, scratch_); break;
        case Mode::chunked: pair_loop<Mode::chunked, want_sums>(isa, p, nl, law, dt, sums, buffers, scratch_); break;
        case Mode::stored:
          pair_loop<Mode::stored, want_sums>(isa, p, nl, law, dt, sums, buffers, scratch_);
          gather(p, nl, buffers);
          break;
      }
    };
    if (sums.wanted) run.template operator()<true>();
    else run.template operator()<false>();
  }

 private:
  // The 8-lane kernel's records of particles [begin, end), split like the integrator's loops.
  static void fill_records(const Particles& p, ParticleRecords& records, std::size_t begin, std::size_t end,
                           int n_threads) {
    if (n_threads == 1) {
      records.fill(p, begin, end);
      return;
    }
#pragma omp parallel
    {
      const auto [first, last] = this_thread_range(end - begin);
      records.fill(p, begin + first, begin + last);
    }
  }

  // How pair forces reach the particles (see the top of this file).
  enum class Mode { direct, chunked, stored };
  using Prepared = typename Law::Prepared;
  // How the contacts reach the lanes. 8 lanes (AVX-512): the particle records of 8 contacts are
  // loaded whole and transposed in registers (contact/avx512_lanes.hpp). 2 and 4 lanes: the
  // law's vectors are filled from the particle arrays lane by lane and the forces added from
  // the lanes. Measured on SS4096 (bench/ss4096, medians of 3 interleaved rounds, 1 x 1):
  // 8 lanes with records 16.6 Mps/s; before them, 8 lanes staged through memory 12.1, and
  // filled lane by lane about 10.3; 4 lanes 10.9 packed against 10.1 staged.
  // Owned particles per block: the staged contacts of a block (about 100) stay in L1.
  static constexpr std::size_t kBlock = 32;

  // The particle and pair arrays the passes use. Raw __restrict pointers: the byte-sized
  // touching flags may alias anything, and would otherwise make the compiler reload every
  // vector's data pointer after each store.
  struct Arrays {
    const Vec3* __restrict x;
    const Vec3* __restrict v;
    const Vec3* __restrict w;
    const double* __restrict radius;
    const double* __restrict mass;
    ForceTorque* __restrict ft;  // force and torque, one line per particle
    const std::uint32_t* __restrict first;
    const std::uint32_t* __restrict partner;
    Vec3* __restrict spring;        // tangential spring per pair
    HistoryRest* __restrict rest;   // the other history parts per pair
    std::uint8_t* __restrict touching;
    PairForce* __restrict stored;          // stored mode: the force of every listed pair
    const std::uint16_t* __restrict shared;  // chunked mode: particles several chunks touch (ThreadChunks)
    std::size_t n_owned;
    const std::uint32_t* __restrict owner;   // the owner i of each pair
    const PositionRecord* __restrict position;  // 8-lane kernel: the particle records
    const MotionRecord* __restrict motion;
    // 8-lane direct mode: the records of the owned particles, filled as the blocks reach them.
    ParticleRecords* owned_records_to_fill;
    const Particles* particles;
    bool prefetch;  // ask for the partners ahead (prefetch_partners): only past kPrefetchFrom
  };

  // Per-thread scratch, grown to the largest block and kept between evaluations (scratch_, one
  // cache line apart). `listed` is the chunk's lists of contributions to shared particles, one
  // per writing thread (chunked mode), swapped in from ThreadChunks::listed while the chunk runs:
  // those vectors sit side by side, and appending to them in place would bounce their shared
  // cache line between the cores at every append.
  struct alignas(64) Scratch {  // threads' scratches on separate cache lines
    ContactStage stage;
    PairBlockStage pairs;  // the 8-lane kernel's stage
    std::vector<ContributionList> listed;
    OwnerSums owner_sums;  // want_sums: the owner being summed
  };

  // The next block's partners asked from memory into L2 while this block runs. At large N
  // (beyond the last-level cache) a block's partners are the first touch of their lines this
  // step, in an order the hardware prefetcher does not follow: without this the law waits on
  // their records and the scatter on ft[j] (SS at 262144 particles, 8 lanes: 143 against
  // 110 ns per particle-step, bench_scaling 4). One block ahead is a few microseconds, several
  // memory latencies. `records`: the 8-lane kernel reads the particle records, the others the
  // particle arrays. Inline assembly on x86 because GCC 12 drops __builtin_prefetch here.
  // Below kPrefetchFrom particles (owned and ghosts) their data stay in cache, and the
  // prefetches would only cost issue slots (SS4096: 5 % slower with them).
  static constexpr std::size_t kPrefetchFrom = 16384;
  RHEODEM_INLINE static void ask_for_line(const void* p) {
#if defined(__x86_64__)
    asm volatile("prefetcht1 %0" : : "m"(*static_cast<const char*>(p)));
#else
    __builtin_prefetch(p, 0, 2);
#endif
  }
  template <bool records>
  static void prefetch_partners(const Arrays& a, std::uint32_t k_begin, std::uint32_t k_end) {
    constexpr auto ask = ask_for_line;
    for (std::uint32_t k = k_begin; k < k_end; ++k) {
      const std::uint32_t j = a.partner[k];
      if constexpr (records) {
        ask(a.position + j);
        ask(a.motion + j);
      } else {
        ask(a.x + j);
        ask(a.v + j);
        ask(a.w + j);
        ask(a.radius + j);
        ask(a.mass + j);
      }
      ask(a.ft + j);
    }
  }

  // The pair-indexed arrays of pairs [k_begin, k_end) (owners, partners, touching flags and the
  // histories the law reads), one request per cache line. They are read in pair order, but
  // among the partners' scattered lines the hardware prefetcher does not keep ahead of them: at
  // 262144 particles (SS, 8 lanes, one core) the loads of the springs and pair indices waited
  // on memory, and asking for them one block ahead took the step from 126-136 to 109-111 ns
  // per particle-step (bench_scaling 4, 3 interleaved rounds). The callers ask for consecutive
  // ranges (8 pairs at a time, or a block of owners' pairs), so each line is asked for once: by
  // the range in which it starts (only the first range's partly covered first line is left out).
  static void prefetch_pair_arrays(const Arrays& a, std::uint32_t k_begin, std::uint32_t k_end) {
    auto lines = [](const void* base, std::size_t element_bytes, std::uint32_t k0, std::uint32_t k1) {
      const char* b = static_cast<const char*>(base);
      for (std::size_t o = (element_bytes * k0 + 63) & ~std::size_t{63}; o < element_bytes * k1; o += 64)
        ask_for_line(b + o);
    };
    lines(a.owner, sizeof(std::uint32_t), k_begin, k_end);
    lines(a.partner, sizeof(std::uint32_t), k_begin, k_end);
    lines(a.touching, sizeof(std::uint8_t), k_begin, k_end);
    if constexpr (Law::has_tangential) lines(a.spring, sizeof(Vec3), k_begin, k_end);
    if constexpr (Law::has_rest_history)
      lines(a.rest, sizeof(HistoryRest), k_begin, k_end);
  }

  // The blocks of owned particles [i_begin, i_end) through both passes, with W lanes. The
  // widths past SSE2 are compiled for their instruction sets by the wrappers below; everything
  // the law calls is inlined into them, so it is compiled for that set too.
  template <int W, Mode mode, bool want_sums>
  RHEODEM_INLINE static void blocks(const Arrays& a, const Prepared& law, double dt, ContactSums& sums,
                                    std::size_t i_begin, std::size_t i_end, Scratch& scratch) {
    for (std::size_t i0 = i_begin; i0 < i_end; i0 += kBlock) {
      if (a.prefetch) {
        const std::uint32_t k0 = a.first[std::min(i_end, i0 + kBlock)], k1 = a.first[std::min(i_end, i0 + 2 * kBlock)];
        prefetch_pair_arrays(a, k0, k1);
        prefetch_partners<false>(a, k0, k1);
      }
      block<W, mode, want_sums>(a, law, dt, sums, i0, std::min(i_end, i0 + kBlock), scratch);
    }
  }
#if RHEODEM_X86_KERNELS
  template <Mode mode, bool want_sums>
  [[gnu::target("avx2")]] static void blocks_avx2(const Arrays& a, const Prepared& law, double dt, ContactSums& sums,
                                                  std::size_t i_begin, std::size_t i_end, Scratch& scratch) {
    blocks<4, mode, want_sums>(a, law, dt, sums, i_begin, i_end, scratch);
  }
  // 8 lanes: blocks of at most PairBlockStage::kPairs listed pairs, whatever their owners (a
  // block may end within an owner's pairs: the next one goes on in pair order). The distance
  // test asks for the data ahead (find_contacts_avx512) up to the range's end.
  // Direct mode fills the records of the next block's owners before a block: a block's partners
  // come earlier in memory (NeighborList::build), so theirs are filled already (ghosts': before
  // the kernel). The owners' records are then read from cache, not written to memory by a pass
  // of their own and read back: 96 bytes per particle-step fewer at 262144 particles. One block
  // ahead, not just before the block: the records are written field by field and loaded whole,
  // which waits for the stores to complete unless they did already.
  template <Mode mode, bool want_sums>
  [[gnu::target(RHEODEM_AVX512_TARGET)]] static void blocks_avx512(const Arrays& a, const Prepared& law, double dt,
                                                                  ContactSums& sums, std::size_t i_begin,
                                                                  std::size_t i_end, Scratch& scratch) {
    const std::uint32_t k_end = a.first[i_end];
    constexpr std::uint32_t B = PairBlockStage::kPairs;
    std::size_t filled = i_begin;  // owned records filled: [i_begin, filled)
    for (std::uint32_t k = a.first[i_begin]; k < k_end; k += B) {
      const std::uint32_t k1 = std::min(k_end, k + B);
      if (a.owned_records_to_fill) {  // up to the owner of the next block's last pair
        const std::size_t upto = std::size_t{a.owner[std::min(k_end, k1 + B) - 1]} + 1;
        if (upto > filled) {
          a.owned_records_to_fill->fill(*a.particles, filled, upto);
          filled = upto;
        }
      }
      pair_block_avx512<mode, want_sums>(a, law, dt, sums, k, k1, k_end, scratch);
    }
  }
#endif
  // The owned particles [i_begin, i_end), whole blocks of the contact sums (or up to the end).
  template <Mode mode, bool want_sums>
  static void run_blocks(KernelIsa isa, const Arrays& a, const Prepared& law, double dt, ContactSums& sums,
                         std::size_t i_begin, std::size_t i_end, Scratch& scratch) {
    pass_blocks<mode, want_sums>(isa, a, law, dt, sums, i_begin, i_end, scratch);
    if constexpr (want_sums) scratch.owner_sums.finish(sums);  // the range's last owner
  }
  template <Mode mode, bool want_sums>
  static void pass_blocks(KernelIsa isa, const Arrays& a, const Prepared& law, double dt, ContactSums& sums,
                          std::size_t i_begin, std::size_t i_end, Scratch& scratch) {
    if constexpr (Law::lanes) {
      switch (isa) {
#if RHEODEM_X86_KERNELS
        case KernelIsa::avx512: return blocks_avx512<mode, want_sums>(a, law, dt, sums, i_begin, i_end, scratch);
        case KernelIsa::avx2: return blocks_avx2<mode, want_sums>(a, law, dt, sums, i_begin, i_end, scratch);
#endif
        case KernelIsa::scalar: return blocks<1, mode, want_sums>(a, law, dt, sums, i_begin, i_end, scratch);
        default: return blocks<2, mode, want_sums>(a, law, dt, sums, i_begin, i_end, scratch);
      }
    } else {
      (void)isa;
      blocks<1, mode, want_sums>(a, law, dt, sums, i_begin, i_end, scratch);
    }
  }

  // want_sums: the contact sums per block (ContactSums).
  template <Mode mode, bool want_sums>
  static void pair_loop(KernelIsa isa, Particles& p, NeighborList& nl, const Prepared& law_params, double dt,
                        ContactSums& sums, KernelBuffers& buffers, std::vector<Scratch>& scratch_of_thread) {
    // A local copy: the compiler can keep the constants in registers, where a reference
    // would have to be re-read after every store that might alias it.
    const Prepared law = law_params;
    ThreadChunks& chunks = buffers.chunks;
    const Arrays a{p.x.data(), p.v.data(), p.w.data(), p.radius.data(), p.mass.data(),
                   p.ft.data(), nl.first_data(), nl.partner_data(), nl.spring_data(), nl.rest_data(),
                   nl.touching_data(), buffers.force.data(), chunks.shared.data(), p.n_owned,
                   nl.owner_data(), buffers.records.position.data(), buffers.records.motion.data(),
                   mode == Mode::direct && buffers.records_wanted ? &buffers.records : nullptr, &p,
                   p.size() > kPrefetchFrom};
    if constexpr (mode == Mode::direct) {
      Scratch& scratch = scratch_of_thread[0];
      run_blocks<mode, want_sums>(isa, a, law, dt, sums, 0, a.n_owned, scratch);
    } else if constexpr (mode == Mode::chunked) {
      const int n_chunks = chunks.n_chunks();
#pragma omp parallel
      {
        // Normally one chunk per thread; a smaller team than planned takes several each.
        const int me = omp_thread_id(), team = omp_team_size();
        Scratch& scratch = scratch_of_thread[me];
        const bool with_records = isa == KernelIsa::avx512;  // the same for every thread
        if (with_records) {
          // The boundary exchange (ThreadChunks::exports): each thread packs what the other
          // chunks read of the particles it writes, before any chunk fills its records.
          for (int d = me; d < n_chunks; d += team)
            for (int c = 0; c < n_chunks; ++c)
              if (c != d) chunks.exports[d][c].pack(p, chunks.imports[c][d]);
#pragma omp barrier
        }
        for (int c = me; c < n_chunks; c += team) {
          scratch.listed.swap(chunks.listed[c]);  // its storage, kept from the last evaluation
          // Other threads read these lines last evaluation: take them back before the pair loop
          // appends to them (claim_for_writing).
          for (auto& to : scratch.listed) {
            claim_for_writing(to.data(), to.data() + to.size());
            to.clear();
          }
          const auto started = std::chrono::steady_clock::now();  // for the balance
          const auto [i0, i1] = chunks.owned_range(c);
          // This thread's copies, on its own stack: no line that another thread writes.
          Arrays mine = a;
          const Prepared law_mine = law;
          if (with_records) {
            ParticleRecords& records = chunks.records[c].records;
            records.resize(p.size());
            records.fill(p, i0, i1);
            records.fill(p, chunks.imports[c][c]);
            for (int d = 0; d < n_chunks; ++d)
              if (d != c) records.fill(chunks.imports[c][d], chunks.exports[d][c]);
            mine.position = records.position.data();
            mine.motion = records.motion.data();
          }
          if constexpr (want_sums) sums.zero(i0, i1);
          run_blocks<mode, want_sums>(isa, mine, law_mine, dt, sums, i0, i1, scratch);
          scratch.listed.swap(chunks.listed[c]);
          chunks.records[c].seconds += seconds_since(started);
        }
#pragma omp barrier
        // The listed contributions, chunk after chunk, each added by the thread that writes
        // its particle (its owned range, its ghosts in ghost_writers), so their lines stay in
        // its cache. (A smaller team than planned: thread me takes writers me, me + team, ...)
        for (int d = me; d < n_chunks; d += team)
          for (int c = 0; c < n_chunks; ++c)
            for (const SharedContribution& s : chunks.listed[c][d]) {
              a.ft[s.target].f += s.force;
              a.ft[s.target].t += s.torque;
            }
      }
    } else {
#pragma omp parallel
      {
        Scratch& scratch = scratch_of_thread[omp_thread_id()];
        // Ranges of whole blocks of the contact sums, each summed by one thread.
        constexpr std::size_t grain = ContactSums::kBlock;
        const std::size_t n_ranges = (a.n_owned + grain - 1) / grain;
#pragma omp for schedule(dynamic, 1)
        for (std::size_t b = 0; b < n_ranges; ++b)
          run_blocks<mode, want_sums>(isa, a, law, dt, sums, b * grain, std::min(a.n_owned, (b + 1) * grain),
                                      scratch);
      }
    }
  }

  // Both passes over the block of owned particles [i0, i1).
  template <int W, Mode mode, bool want_sums>
  RHEODEM_INLINE static void block(const Arrays& a, const Prepared& law, double dt, ContactSums& sums,
                                   std::size_t i0, std::size_t i1, Scratch& scratch) {
    ContactStage& stage = scratch.stage;
    stage.reserve(a.first[i1] - a.first[i0]);
    const std::uint32_t n_contacts = find_contacts<mode>(a, i0, i1, stage);
    if (n_contacts == 0) return;
    if constexpr (W == 1) evaluate_one_by_one<mode, want_sums>(a, law, dt, sums, stage, n_contacts, scratch);
    else evaluate_packed<W, mode, want_sums>(a, law, dt, sums, stage, n_contacts, scratch);
  }

  // Pass 1 over the pairs of owned particles [i0, i1): returns how many are in contact, staged
  // in pair order.
  template <Mode mode>
  RHEODEM_INLINE static std::uint32_t find_contacts(const Arrays& a, std::size_t i0, std::size_t i1,
                                                    ContactStage& stage) {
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
    using F = ContactStage;
    std::uint32_t* __restrict index = stage.pair_index.data();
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
        // Branch-free append: always written, kept only if in contact.
        double* __restrict e = stage.slot(n);
        e[F::at(F::rx)] = rij.x;
        e[F::at(F::ry)] = rij.y;
        e[F::at(F::rz)] = rij.z;
        e[F::at(F::d2)] = d2;
        index[3 * n] = static_cast<std::uint32_t>(i);
        index[3 * n + 1] = j;
        index[3 * n + 2] = k;
        n += in_contact;
        // Contacts made or broken are rare, so this branch is well predicted (a test of
        // `was && !in` would branch on the unpredictable flag itself). A broken contact
        // forgets its history.
        if (was_touching != in_contact) {
          touching[k] = static_cast<std::uint8_t>(in_contact);
          if (!in_contact) {
            spring[k] = {};
            if constexpr (Law::has_rest_history) rest[k] = {};
          }
        }
        if constexpr (mode == Mode::stored) stored[k] = PairForce{};  // contacts overwrite it in pass 2
      }
    }
    return n;
  }

  // The law's input for contact c, one contact at a time.
  RHEODEM_INLINE static ContactInput contact_input(const Arrays& a, ContactStage& st, std::uint32_t c, double dt) {
    const std::uint32_t i = st.pair_index[3 * c], j = st.pair_index[3 * c + 1];
    using F = ContactStage;
    const double* e = st.slot(c);
    const Vec3 rij{e[F::at(F::rx)], e[F::at(F::ry)], e[F::at(F::rz)]};
    const double d2 = e[F::at(F::d2)];
    // 1/|r| as |r| (1/|r|^2): the sqrt and the division run in parallel, not in series.
    const double dist = std::sqrt(d2);
    const double inv_d2 = 1.0 / d2;
    ContactInput in;
    in.n = (dist * inv_d2) * rij;
    in.r_i = a.radius[i];
    in.r_j = a.radius[j];
    in.overlap = (in.r_i + in.r_j) - dist;
    in.v_rel = a.v[i] - a.v[j];
    in.w_i = a.w[i];
    in.w_j = a.w[j];
    const double m_i = a.mass[i], m_j = a.mass[j];
    in.m_eff = m_i * m_j / (m_i + m_j);
    in.dt = dt;
    return in;
  }

  // Pass 2 for laws with scalar-only parts: each contact through the law with its whole history.
  template <Mode mode, bool want_sums>
  RHEODEM_INLINE static void evaluate_one_by_one(const Arrays& a, const Prepared& law, double dt,
                                                 ContactSums& sums, ContactStage& st, std::uint32_t n_contacts,
                                                 Scratch& scratch) {
    Vec3* __restrict spring = a.spring;
    HistoryRest* __restrict rest = a.rest;
    ForceSink<mode, want_sums> sink(a, sums, st, scratch, st.pair_index[0]);
    for (std::uint32_t c = 0; c < n_contacts; ++c) {
      const std::uint32_t k = st.pair_index[3 * c + 2];
      // (Laws without the rest neither read nor change it, and the list then holds none.)
      ContactHistory h = joined(spring[k], Law::has_rest_history ? rest[k] : HistoryRest{});
      const PairForce pf = Law::evaluate(contact_input(a, st, c, dt), h, law);
      spring[k] = h.tangential_spring;
      if constexpr (Law::has_rest_history) rest[k] = rest_of(h);
      sink.add(c, pf.force, pf.torque_i, pf.torque_j);
    }
    sink.flush();
  }

  // The fields of ContactHistory that lane-capable parts use, for W contacts.
  template <class R>
  struct LaneHistory {
    VecOf<R> tangential_spring;
  };

  // Pass 2, packed: the partner data straight into the lanes, the results straight out of them.
  template <int W, Mode mode, bool want_sums>
  RHEODEM_INLINE static void evaluate_packed(const Arrays& a, const Prepared& law, double dt, ContactSums& sums,
                                             ContactStage& st, std::uint32_t n_contacts, Scratch& scratch) {
    using R = LanesOf<W>;
    using F = ContactStage;
    const Vec3* __restrict v = a.v;
    const Vec3* __restrict w = a.w;
    const double* __restrict radius = a.radius;
    const double* __restrict mass = a.mass;
    Vec3* __restrict spring = a.spring;
    const std::uint32_t* __restrict index = st.pair_index.data();
    // The padding of the last vector repeats the last contact (its lanes' results are dropped).
    const std::uint32_t padded = (n_contacts + W - 1) / W * W;
    for (std::uint32_t c = n_contacts; c < padded; ++c) st.copy(n_contacts - 1, c, F::rx, F::d2);
    ForceSink<mode, want_sums> sink(a, sums, st, scratch, index[0]);
    for (std::uint32_t c = 0; c < n_contacts; c += W) {
      auto load = [&](F::Field f) {
        R r;
        std::memcpy(&r, st.slot(c) + F::at(f), sizeof r);
        return r;
      };
      std::uint32_t I[W], J[W], K[W];
      for (int l = 0; l < W; ++l) {
        const std::uint32_t q = std::min(c + l, n_contacts - 1);
        I[l] = index[3 * q];
        J[l] = index[3 * q + 1];
        K[l] = index[3 * q + 2];
      }
      ContactInputT<R> in;
      VecOf<R> vi{}, vj{};  // (filled lane by lane below; {} keeps GCC from warning)
      R m_i, m_j;
      LaneHistory<R> h;
      for (int l = 0; l < W; ++l) {
        in.r_i[l] = radius[I[l]];
        in.r_j[l] = radius[J[l]];
        m_i[l] = mass[I[l]];
        m_j[l] = mass[J[l]];
        vi.x[l] = v[I[l]].x; vi.y[l] = v[I[l]].y; vi.z[l] = v[I[l]].z;
        vj.x[l] = v[J[l]].x; vj.y[l] = v[J[l]].y; vj.z[l] = v[J[l]].z;
        in.w_i.x[l] = w[I[l]].x; in.w_i.y[l] = w[I[l]].y; in.w_i.z[l] = w[I[l]].z;
        in.w_j.x[l] = w[J[l]].x; in.w_j.y[l] = w[J[l]].y; in.w_j.z[l] = w[J[l]].z;
        if constexpr (Law::has_tangential) {
          h.tangential_spring.x[l] = spring[K[l]].x;
          h.tangential_spring.y[l] = spring[K[l]].y;
          h.tangential_spring.z[l] = spring[K[l]].z;
        }
      }
      const VecOf<R> rij{load(F::rx), load(F::ry), load(F::rz)};
      const R d2 = load(F::d2);
      const R dist = square_root(d2);
      const R inv_d2 = 1.0 / d2;
      in.n = (dist * inv_d2) * rij;
      in.overlap = (in.r_i + in.r_j) - dist;
      in.v_rel = vi - vj;
      in.m_eff = m_i * m_j / (m_i + m_j);
      in.dt = dt;
      const PairForceT<R> pf = Law::finish(Law::start(in, h, law), h, law);
      const std::uint32_t n_lanes = std::min<std::uint32_t>(W, n_contacts - c);
      for (std::uint32_t l = 0; l < n_lanes; ++l) {
        if constexpr (Law::has_tangential) spring[K[l]] = lane(h.tangential_spring, l);
        sink.add(c + l, lane(pf.force, l), lane(pf.torque_i, l), lane(pf.torque_j, l));
      }
    }
    sink.flush();
  }

#if RHEODEM_X86_KERNELS
  // The 8-lane kernel over the listed pairs [k_begin, k_end): distance test, law, scatter.
  template <Mode mode, bool want_sums>
  RHEODEM_AVX512_INLINE static void pair_block_avx512(const Arrays& a, const Prepared& law, double dt,
                                                      ContactSums& sums, std::uint32_t k_begin,
                                                      std::uint32_t k_end, std::uint32_t range_end,
                                                      Scratch& scratch) {
    PairBlockStage& st = scratch.pairs;
    const std::uint32_t n = find_contacts_avx512<mode>(a, k_begin, k_end, range_end, st);
    if (n == 0) return;
    st.pad(n, (n + 7) / 8 * 8);
    evaluate_avx512(a, law, dt, st, n);
    scatter_forces<mode, want_sums>(a, sums, st, n, scratch);
  }

  // Pass 1, 8 listed pairs at a time: the distance test of find_contacts, with the touching
  // pairs compressed into the stage in pair order. With each 8 pairs it asks for the partners
  // of the 8 pairs one block (kPairs) ahead and for the pair arrays of those two blocks ahead,
  // up to range_end: spread over the block, the requests find the memory's queues free; asked
  // all at once at the block's start (512 requests and more), they did not: SS at 262144
  // particles 110.9-124.6 against 94.3-121.8 ns per particle-step (median 117 against 98.5),
  // at 32768 80.1-98.6 against 76.5-85.2 (86 against 80), bench_scaling, one core, 4
  // interleaved rounds; 64 pairs ahead instead of 128 within the spread.
  template <Mode mode>
  RHEODEM_AVX512_INLINE static std::uint32_t find_contacts_avx512(const Arrays& a, std::uint32_t k_begin,
                                                                 std::uint32_t k_end, std::uint32_t range_end,
                                                                 PairBlockStage& st) {
    using F = PairBlockStage;
    if constexpr (mode == Mode::stored)
      for (std::uint32_t k = k_begin; k < k_end; ++k) a.stored[k] = PairForce{};  // contacts overwrite it
    const __m256i lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    std::uint32_t n = 0;
    constexpr std::uint32_t ahead = PairBlockStage::kPairs;
    for (std::uint32_t k = k_begin; k < k_end; k += 8) {
      if (a.prefetch) {
        prefetch_pair_arrays(a, std::min(range_end, k + 2 * ahead), std::min(range_end, k + 2 * ahead + 8));
        prefetch_partners<true>(a, std::min(range_end, k + ahead), std::min(range_end, k + ahead + 8));
      }
      const std::uint32_t left = k_end - k;
      const __mmask8 valid = left >= 8 ? 0xff : static_cast<__mmask8>((1u << left) - 1);
      // Lanes past the block's end read particle 0: a valid record, and their results are masked.
      const __m256i I = _mm256_maskz_loadu_epi32(valid, a.owner + k);
      const __m256i J = _mm256_maskz_loadu_epi32(valid, a.partner + k);
      alignas(32) std::uint32_t ii[8], jj[8];
      _mm256_store_si256(reinterpret_cast<__m256i*>(ii), I);
      _mm256_store_si256(reinterpret_cast<__m256i*>(jj), J);
      __m512d xi, yi, zi, ri, xj, yj, zj, rj;
      load_positions(a.position, ii, xi, yi, zi, ri);
      load_positions(a.position, jj, xj, yj, zj, rj);
      // The scalar test's operations in its order: r_ij = x_i - x_j, |r|^2 = (x^2 + y^2) + z^2,
      // in contact unless |r|^2 >= (r_i + r_j)^2.
      const __m512d rx = _mm512_sub_pd(xi, xj), ry = _mm512_sub_pd(yi, yj), rz = _mm512_sub_pd(zi, zj);
      const __m512d d2 =
          _mm512_add_pd(_mm512_add_pd(_mm512_mul_pd(rx, rx), _mm512_mul_pd(ry, ry)), _mm512_mul_pd(rz, rz));
      const __m512d rsum = _mm512_add_pd(ri, rj);
      const __mmask8 in = _mm512_mask_cmp_pd_mask(valid, d2, _mm512_mul_pd(rsum, rsum), _CMP_NGE_UQ);
      // Compressed in registers, then stored whole: the stage has room for 8 past its last
      // contact, and the lanes past the touching ones are overwritten by the next store.
      _mm512_storeu_pd(st.data[F::rx] + n, _mm512_maskz_compress_pd(in, rx));
      _mm512_storeu_pd(st.data[F::ry] + n, _mm512_maskz_compress_pd(in, ry));
      _mm512_storeu_pd(st.data[F::rz] + n, _mm512_maskz_compress_pd(in, rz));
      _mm512_storeu_pd(st.data[F::d2] + n, _mm512_maskz_compress_pd(in, d2));
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(st.i + n), _mm256_maskz_compress_epi32(in, I));
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(st.j + n), _mm256_maskz_compress_epi32(in, J));
      const __m256i K = _mm256_add_epi32(_mm256_set1_epi32(static_cast<int>(k)), lane);
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(st.k + n), _mm256_maskz_compress_epi32(in, K));
      const __m128i flags = _mm_maskz_loadu_epi8(valid, a.touching + k);
      const __mmask8 was = static_cast<__mmask8>(_mm_test_epi8_mask(flags, flags));
      if (was != in) [[unlikely]] update_touching(a, k, was, in);  // contacts made or broken are rare
      n += static_cast<std::uint32_t>(__builtin_popcount(in));
    }
    return n;
  }

  // Pairs k + l whose touching flag changed (bit l of was != in): new flag; a broken contact
  // forgets its history (as in find_contacts).
  static void update_touching(const Arrays& a, std::uint32_t k, unsigned was, unsigned in) {
    for (unsigned changed = was ^ in; changed; changed &= changed - 1) {
      const unsigned l = static_cast<unsigned>(__builtin_ctz(changed));
      const bool now = (in >> l) & 1u;
      a.touching[k + l] = static_cast<std::uint8_t>(now);
      if (!now) {
        a.spring[k + l] = {};
        if constexpr (Law::has_rest_history) a.rest[k + l] = {};
      }
    }
  }

  // Pass 2, 8 contacts at a time: their records transposed into the law's vectors (the law's
  // input as in evaluate_lanes), the results into the stage.
  RHEODEM_AVX512_INLINE static void evaluate_avx512(const Arrays& a, const Prepared& law, double dt,
                                                    PairBlockStage& st, std::uint32_t n_contacts) {
    using R = Lanes8;
    using F = PairBlockStage;
    for (std::uint32_t c = 0; c < n_contacts; c += 8) {
      const MotionLanes mi = load_motions(a.motion, st.i + c);
      const MotionLanes mj = load_motions(a.motion, st.j + c);
      const VecOf<R> rij{(R)_mm512_load_pd(st.data[F::rx] + c), (R)_mm512_load_pd(st.data[F::ry] + c),
                         (R)_mm512_load_pd(st.data[F::rz] + c)};
      const R d2 = (R)_mm512_load_pd(st.data[F::d2] + c);
      // The IEEE square root, and the normal scaled component by component: as square_root and
      // operator* do, written out because Clang refuses to pass 8-lane vectors by value from
      // this AVX-512 function to a function compiled without it.
      const R dist = (R)_mm512_sqrt_pd((__m512d)d2);
      const R inv_d2 = 1.0 / d2;
      const R scale = dist * inv_d2;
      ContactInputT<R> in;
      in.n = {scale * rij.x, scale * rij.y, scale * rij.z};
      in.r_i = mi.r;
      in.r_j = mj.r;
      in.overlap = (in.r_i + in.r_j) - dist;
      in.v_rel = {mi.vx - mj.vx, mi.vy - mj.vy, mi.vz - mj.vz};
      in.w_i = {mi.wx, mi.wy, mi.wz};
      in.w_j = {mj.wx, mj.wy, mj.wz};
      in.m_eff = mi.m * mj.m / (mi.m + mj.m);
      in.dt = dt;
      LaneHistory<R> h;
      if constexpr (Law::has_tangential)
        load_vec3s(a.spring, st.k + c, h.tangential_spring.x, h.tangential_spring.y, h.tangential_spring.z);
      const PairForceT<R> pf = Law::finish(Law::start(in, h, law), h, law);
      // (No lambda here: it would not be compiled for AVX-512.)
      double* out = &st.data[0][c];
      constexpr std::size_t stride = PairBlockStage::kCap;
      std::memcpy(out + F::fx * stride, &pf.force.x, sizeof(R));
      std::memcpy(out + F::fy * stride, &pf.force.y, sizeof(R));
      std::memcpy(out + F::fz * stride, &pf.force.z, sizeof(R));
      std::memcpy(out + F::tix * stride, &pf.torque_i.x, sizeof(R));
      std::memcpy(out + F::tiy * stride, &pf.torque_i.y, sizeof(R));
      std::memcpy(out + F::tiz * stride, &pf.torque_i.z, sizeof(R));
      std::memcpy(out + F::tjx * stride, &pf.torque_j.x, sizeof(R));
      std::memcpy(out + F::tjy * stride, &pf.torque_j.y, sizeof(R));
      std::memcpy(out + F::tjz * stride, &pf.torque_j.z, sizeof(R));
      if constexpr (Law::has_tangential) {
        std::memcpy(out + F::sx * stride, &h.tangential_spring.x, sizeof(R));
        std::memcpy(out + F::sy * stride, &h.tangential_spring.y, sizeof(R));
        std::memcpy(out + F::sz * stride, &h.tangential_spring.z, sizeof(R));
      }
    }
  }
#endif

  // Pass 2c: the staged results to the particles and springs, contact by contact in pair order.
  template <Mode mode, bool want_sums, class Stage>
  RHEODEM_INLINE static void scatter_forces(const Arrays& a, ContactSums& sums, Stage& st, std::uint32_t n_contacts,
                                            Scratch& scratch) {
    Vec3* __restrict spring = a.spring;
    ForceSink<mode, want_sums, Stage> sink(a, sums, st, scratch, st.owner(0));
    for (std::uint32_t c = 0; c < n_contacts; ++c) {
      if constexpr (Law::has_tangential) spring[st.pair(c)] = st.spring(c);
      sink.add(c, st.force(c), st.torque_i(c), st.torque_j(c));
    }
    sink.flush();
  }

  // Where the contacts' forces go, in pair order, and their sums. Direct and chunked modes add
  // them to i and j (chunked: a shared particle's contribution is listed instead); the contacts
  // of one owner i come one after another, so its force and torque, and with want_sums its
  // virial and contact counts, are summed in registers (in the same order, so bitwise the same
  // sums) and stored once, instead of a store-to-load round trip per contact; nothing else
  // writes f[i] meanwhile (j != i). The sums go to the thread's OwnerSums, which adds them to
  // the owner's block once its contacts end. Stored mode keeps each pair's force for the gather.
  template <Mode mode, bool want_sums, class Stage = ContactStage>
  struct ForceSink {
    const Arrays& a;
    ContactSums& sums;
    Stage& st;
    Scratch& scratch;
    std::uint32_t owner;
    Vec3 f_owner, t_owner;
    ContactTally tally_owner;  // want_sums: the owner's sums so far (OwnerSums)
    RHEODEM_INLINE ForceSink(const Arrays& arrays, ContactSums& s, Stage& stage, Scratch& sc, std::uint32_t first_owner)
        : a(arrays), sums(s), st(stage), scratch(sc), owner(first_owner) {
      load_owner();
    }
    RHEODEM_INLINE void add(std::uint32_t c, const Vec3& force, const Vec3& torque_i, const Vec3& torque_j) {
      const std::uint32_t i = st.owner(c), j = st.partner(c);
      if ((mode != Mode::stored || want_sums) && i != owner) {
        flush();
        owner = i;
        load_owner();
      }
      if constexpr (want_sums) tally_owner.add(st.rij(c), force, j >= a.n_owned);
      if constexpr (mode == Mode::stored) {
        a.stored[st.pair(c)] = {force, torque_i, torque_j};
        return;
      }
      if (mode == Mode::chunked && a.shared[i]) {
        scratch.listed[a.shared[i] - 1].push_back({i, force, torque_i});
      } else {
        f_owner += force;
        t_owner += torque_i;
      }
      if (mode == Mode::chunked && a.shared[j]) {
        scratch.listed[a.shared[j] - 1].push_back({j, -force, torque_j});
      } else {
        a.ft[j].f -= force;
        a.ft[j].t += torque_j;
      }
    }
    RHEODEM_INLINE void flush() {
      if constexpr (want_sums) scratch.owner_sums.tally = tally_owner;
      if constexpr (mode == Mode::stored) return;
      a.ft[owner].f = f_owner;
      a.ft[owner].t = t_owner;
    }

   private:
    RHEODEM_INLINE void load_owner() {
      if constexpr (want_sums) {
        scratch.owner_sums.start(owner, sums);
        tally_owner = scratch.owner_sums.tally;
      }
      if constexpr (mode != Mode::stored) {
        f_owner = a.ft[owner].f;
        t_owner = a.ft[owner].t;
      }
    }
  };

  // Adds, for each particle, its pair forces in increasing pair order, as the direct path does.
  static void gather(Particles& p, const NeighborList& nl, const KernelBuffers& buffer) {
    const std::size_t n = p.size();
#pragma omp parallel for schedule(static)
    for (std::size_t a = 0; a < n; ++a) {
      Vec3 f = p.ft[a].f, t = p.ft[a].t;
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
      p.ft[a] = {f, t};
    }
  }

  mutable std::vector<Scratch> scratch_;  // one per thread
};

}  // namespace rheodem
