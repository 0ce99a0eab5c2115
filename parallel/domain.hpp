#pragma once
// Domain decomposition: a Cartesian grid of MPI ranks over the (breathing) box. Each rank owns
// the particles in its sub-box. The grid's planes are fractions of the box, so the sub-boxes
// follow the box when stress control changes L_y: equal slabs at first, then, with balancing,
// moved at every pair-list rebuild so that each slab of the grid holds as many particles as
// the others (balance()): a split-bottom wedge's bounding box is mostly empty near the axis.
// A default-constructed Domain is serial and makes no MPI calls at all (unit tests run without
// MPI_Init).
#include <mpi.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "core/vec3.hpp"

namespace rheodem {

class ThreadTeam;

class Domain {
 public:
  Domain() = default;  // serial, no MPI
  // dims: ranks per axis, 0 = let MPI_Dims_create choose. shared_memory_halo: the halo's
  // messages may go through shared memory when all ranks share a node (parallel/shared_mailbox).
  // by_time: balance() is to be given each rank's measured seconds per particle (parallel.balance_by).
  Domain(MPI_Comm comm, std::array<int, 3> dims, bool balancing = true, bool shared_memory_halo = true,
         bool by_time = false);
  // Member `member` of a team of threads that work like ranks (parallel/thread_team.hpp): the
  // team's members are the grid's ranks, and no MPI call is made (dims as MPI_Dims_create would
  // choose them, 0 = automatic).
  Domain(std::shared_ptr<ThreadTeam> team, int member, std::array<int, 3> dims, bool balancing = true,
         bool by_time = false);

  // The grid MPI_Dims_create would choose for n ranks with the axes of `dims` that are not 0
  // fixed; empty when they do not fit n (no MPI call: also before MPI_Init).
  static std::vector<int> grid_for(int n, std::array<int, 3> dims);

  bool parallel() const { return size_ > 1; }
  int rank() const { return rank_; }
  int size() const { return size_; }
  MPI_Comm comm() const { return comm_; }
  // The team whose members are this domain's ranks; nullptr for MPI ranks (or serial).
  ThreadTeam* team() const { return team_.get(); }
  bool shared_memory_halo() const { return shared_memory_halo_; }
  const std::array<int, 3>& dims() const { return dims_; }
  const std::array<int, 3>& coords() const { return coords_; }

  Vec3 lo(const Vec3& box) const;
  Vec3 hi(const Vec3& box) const;
  // Rank owning position x of the box [0, L) (coordinates outside are clamped).
  int owner_of(const Vec3& x, const Vec3& box) const;
  // Calls f(rank) for every rank whose sub-box extended by `width` contains x.
  template <class F>
  void for_each_rank_near(const Vec3& x, double width, const Vec3& box, F&& f) const;

  // Reductions over all ranks (identity when serial).
  double sum(double v) const;
  long sum(long v) const;
  double max(double v) const;
  void sum_in_place(double* v, int n) const;
  void sum_in_place(long* v, int n) const;
  void sum_in_place(unsigned long long* v, int n) const;
  void max_in_place(int* v, int n) const;
  // v[0, n_sum) summed and v[n_sum, n_sum + n_max) maximised over ranks in one collective (the
  // step's one meeting before the rebuild test). The ranks' values are combined in rank order
  // on every rank, so every rank gets bitwise the same result whatever MPI's algorithm.
  void sum_and_max_in_place(double* v, int n_sum, int n_max) const;
  int min(int v) const;
  // Rank `root`'s s on every rank.
  void broadcast(std::string& s, int root) const;

  // Collective. With balancing on, moves the grid's planes along every axis split over several
  // ranks to the quantiles of the particles' coordinates along it (all ranks' owned particles
  // x[0, n)), so that each slab holds 1/dims of them, keeping every slab at least min_width
  // wide. Each of this rank's particles counts `weight` (every rank passes its own): 1 balances
  // the particle counts, and the planes then depend only on the set of positions, not on which
  // rank holds which; a rank's measured seconds per particle balances the ranks' times instead
  // (balances_by_time()), so that a slower core or a denser region gets fewer particles.
  void balance(const std::vector<Vec3>& x, std::size_t n, const Vec3& box, double min_width, double weight = 1.0);
  // parallel.balance_by = "time": the caller passes its measured cost per particle as the weight.
  bool balances_by_time() const { return balancing_ && by_time_; }
  // The grid's planes along axis d, as fractions of the box: dims[d] + 1 values from 0 to 1.
  const std::vector<double>& planes(int d) const { return planes_[d]; }

 private:
  // The slab along axis d that holds the fraction f of the box (outside [0, 1): the edge slab).
  int slab_of(double f, int d) const {
    const std::vector<double>& c = planes_[d];
    return static_cast<int>(std::upper_bound(c.begin() + 1, c.end() - 1, f) - (c.begin() + 1));
  }
  void split_equally(int d);  // the planes along axis d: dims[d] slabs of equal width
  int rank_of(const std::array<int, 3>& c) const { return (c[2] * dims_[1] + c[1]) * dims_[0] + c[0]; }
  void set_grid(std::array<int, 3> d);  // dims_, coords_ and equal planes for rank_ of size_
  MPI_Comm comm_ = MPI_COMM_NULL;
  std::shared_ptr<ThreadTeam> team_;
  int rank_ = 0, size_ = 1;
  std::array<int, 3> dims_{1, 1, 1}, coords_{0, 0, 0};
  std::array<std::vector<double>, 3> planes_{{{0.0, 1.0}, {0.0, 1.0}, {0.0, 1.0}}};
  bool balancing_ = false;
  bool by_time_ = false;
  bool shared_memory_halo_ = false;
};

template <class F>
void Domain::for_each_rank_near(const Vec3& x, double width, const Vec3& box, F&& f) const {
  int c_lo[3], c_hi[3];
  for (int d = 0; d < 3; ++d) {
    // Like owner_of: the edge ranks also take what lies beyond the box (open faces).
    c_lo[d] = slab_of((x[d] - width) / box[d], d);
    c_hi[d] = slab_of((x[d] + width) / box[d], d);
  }
  for (int cz = c_lo[2]; cz <= c_hi[2]; ++cz)
    for (int cy = c_lo[1]; cy <= c_hi[1]; ++cy)
      for (int cx = c_lo[0]; cx <= c_hi[0]; ++cx) f(rank_of({cx, cy, cz}));
}

}  // namespace rheodem
