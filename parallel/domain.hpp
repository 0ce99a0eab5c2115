#pragma once
// Domain decomposition: a Cartesian grid of MPI ranks over the (breathing) box. Each rank owns
// the particles in its sub-box, given as fractions of the box so the sub-boxes follow the box
// when stress control changes L_y. A default-constructed Domain is serial and makes no MPI
// calls at all (unit tests run without MPI_Init).
#include <mpi.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "core/vec3.hpp"

namespace rheodem {

class Domain {
 public:
  Domain() = default;  // serial, no MPI
  // dims: ranks per axis, 0 = let MPI_Dims_create choose.
  Domain(MPI_Comm comm, std::array<int, 3> dims);

  bool parallel() const { return size_ > 1; }
  int rank() const { return rank_; }
  int size() const { return size_; }
  MPI_Comm comm() const { return comm_; }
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

 private:
  int rank_of(const std::array<int, 3>& c) const { return (c[2] * dims_[1] + c[1]) * dims_[0] + c[0]; }
  MPI_Comm comm_ = MPI_COMM_NULL;
  int rank_ = 0, size_ = 1;
  std::array<int, 3> dims_{1, 1, 1}, coords_{0, 0, 0};
};

template <class F>
void Domain::for_each_rank_near(const Vec3& x, double width, const Vec3& box, F&& f) const {
  int c_lo[3], c_hi[3];
  for (int d = 0; d < 3; ++d) {
    const double w = box[d] / dims_[d];
    // Clamped like owner_of: the edge ranks also take what lies beyond the box (open faces).
    c_lo[d] = std::clamp(static_cast<int>(std::floor((x[d] - width) / w)), 0, dims_[d] - 1);
    c_hi[d] = std::clamp(static_cast<int>(std::floor((x[d] + width) / w)), 0, dims_[d] - 1);
  }
  for (int cz = c_lo[2]; cz <= c_hi[2]; ++cz)
    for (int cy = c_lo[1]; cy <= c_hi[1]; ++cy)
      for (int cx = c_lo[0]; cx <= c_hi[0]; ++cx) f(rank_of({cx, cy, cz}));
}

}  // namespace rheodem
