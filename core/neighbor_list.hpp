#pragma once
// Verlet pair list built from linked cells over owned particles and their ghosts.
//
// - Half list: a pair (i, j) is stored once. A pair of two owned particles is stored at the one
//   of higher index (its partner comes earlier in memory); a pair of an owned particle and a
//   ghost at the owned one where it has the lower global id, the rule that decides which rank
//   computes a pair across ranks (or which image's pair across a periodic face).
// - Per-pair cut-off r_i + r_j + skin, so a wide size distribution (w = 3) costs what its
//   actual neighbours cost, not what a cell sized by the largest particle would suggest.
// - Rebuilt only when a pair not listed could have come into contact (Simulation decides, from
//   the displacements since the build relative to the mean flow: max_nonaffine_displacement).
// - Contact histories live in the list (one per pair), as two arrays: the tangential springs,
//   and the rest (HistoryRest), which most laws never touch (kept only for those that do:
//   keep_rest_history). They are carried across rebuilds
//   by global id through Particles::history_store.
#include <cstdint>
#include <vector>

#include "core/contact_history.hpp"
#include "core/particles.hpp"
#include "core/vec3.hpp"

namespace rheodem {

class NeighborList {
 public:
  explicit NeighborList(double skin = 0);

  double skin() const { return skin_; }
  void set_skin(double s) { skin_ = s; }
  // Whether the pairs keep the history parts other than the tangential spring (HistoryRest):
  // only laws with rolling or torsion resistance or the hysteretic normal force use them
  // (ContactLaw::has_rest_history). Off, the list holds no rest array (40 bytes per pair: 54 MB
  // at 262144 particles), history() returns them as zero and set_history() drops them.
  void keep_rest_history(bool on) { keeps_rest_ = on; }
  bool keeps_rest_history() const { return keeps_rest_; }

  // The pair search tests 8 candidates at once where the processor has AVX-512 (the default
  // there), else one at a time; the same list either way. Off: one at a time (tests compare).
  void use_wide_search(bool on);
  bool wide_search() const { return wide_search_; }

  // Builds the list over all particles in p (owned + ghosts) contained in [lo, hi).
  void build(const Particles& p, const Vec3& lo, const Vec3& hi);

  // Largest displacement of an owned particle since the last build beyond the affine map M of
  // the mean flow: max |x - x_build - M x_build| (M = 0: the plain displacement).
  double max_nonaffine_displacement(const Particles& p, const Mat3& M) const;

  // Order of owned particles by cell of a grid of the given cell size over [lo, hi), the cells
  // taken along a Morton (Z-order) curve: neighbours in space become neighbours in memory in all
  // three directions, so the pair loop's partners of a block of particles lie in a few nearby
  // blocks, not in rows a plane of the box apart (which left the cache at large N).
  static std::vector<std::uint32_t> spatial_order(const Particles& p, const Vec3& lo, const Vec3& hi,
                                                  double cell_size);
  // Position of cell (cx, cy, cz) along the Morton curve (21 bits per coordinate).
  static std::uint64_t morton_key(std::uint32_t cx, std::uint32_t cy, std::uint32_t cz);

  // Which ghosts (0-based among the ghosts) are some listed pair's partner; and the partners
  // renumbered after the others were dropped (slot: Particles::keep_ghosts's map).
  std::vector<std::uint8_t> ghosts_in_pairs(std::size_t n_owned, std::size_t n_ghosts) const;
  void renumber_ghost_partners(std::size_t n_owned, const std::vector<std::uint32_t>& slot);

  // Moves the active histories into p.history_* (with the particle of lower id, keyed by the
  // partner's id), and back.
  void stash_histories(Particles& p) const;
  void restore_histories(const Particles& p);

  std::size_t n_pairs() const { return partner_.size(); }
  std::size_t n_owned() const { return first_.empty() ? 0 : first_.size() - 1; }
  std::size_t n_rebuilds() const { return rebuilds_; }
  // Owned positions when the list was built (what the rebuild test compares against).
  const std::vector<Vec3>& positions_at_build() const { return x_at_build_; }

  // Pairs of owned particle i: indices [first(i), first(i+1)).
  std::uint32_t first(std::size_t i) const { return first_[i]; }
  std::uint32_t partner(std::size_t k) const { return partner_[k]; }
  ContactHistory history(std::size_t k) const { return joined(spring_[k], keeps_rest_ ? rest_[k] : HistoryRest{}); }
  void set_history(std::size_t k, const ContactHistory& h) {
    spring_[k] = h.tangential_spring;
    if (keeps_rest_) rest_[k] = rest_of(h);
  }
  // 1 while the pair is in contact (its history may be non-zero); lets the kernel skip the
  // history of the many listed pairs that are not touching.
  std::uint8_t& touching(std::size_t k) { return touching_[k]; }
  bool is_touching(std::size_t k) const { return touching_[k] != 0; }
  // Raw access for the force kernel's inner loop.
  const std::uint32_t* first_data() const { return first_.data(); }
  const std::uint32_t* partner_data() const { return partner_.data(); }
  // The owned particle i of each pair (the kernels that take the pairs 8 at a time read it).
  const std::uint32_t* owner_data() const { return owner_.data(); }
  Vec3* spring_data() { return spring_.data(); }
  HistoryRest* rest_data() { return rest_.data(); }  // null without keep_rest_history
  std::uint8_t* touching_data() { return touching_.data(); }

  // For the deterministic threaded gather: the pairs touching particle a (owned or ghost), in
  // increasing pair order, encoded as 2*pair + (a is the j of the pair).
  std::uint32_t incidence_first(std::size_t a) const { return inc_first_[a]; }
  std::uint32_t incidence(std::size_t k) const { return inc_[k]; }
  void build_incidence(std::size_t n_particles);

 private:
  void resize_pair_arrays();
  void start_pair_arrays(std::size_t i0, std::size_t i1);
  double skin_;
  bool wide_search_;
  bool keeps_rest_ = true;
  std::vector<std::uint32_t> first_, partner_, owner_;
  std::vector<Vec3> spring_;        // tangential spring per pair
  std::vector<HistoryRest> rest_;  // the other history parts per pair
  std::vector<std::uint8_t> touching_;
  std::vector<Vec3> x_at_build_;
  std::vector<std::uint32_t> inc_first_, inc_;
  std::size_t rebuilds_ = 0;
  // cell scratch
  std::vector<std::uint32_t> cell_first_, cell_members_;
  std::vector<double> cell_x_, cell_y_, cell_z_;  // members' positions, in member order
  std::vector<double> cell_r_;                     // members' radii
  std::vector<std::int64_t> cell_id_;  // members' global ids
  // stash_histories' scratch, per range of owned particles: the active pairs with the particle
  // that keeps each, and per keeper first the range's count, then its next slot; per keeper the
  // total. Kept between rebuilds.
  struct Kept {
    std::uint32_t keeper, pair;
  };
  mutable std::vector<std::vector<Kept>> stash_kept_;
  mutable std::vector<std::vector<std::uint32_t>> stash_slot_;
  mutable std::vector<std::uint32_t> stash_total_;
};

}  // namespace rheodem
