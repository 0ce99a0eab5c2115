#include "parallel/domain.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace rheodem {

Domain::Domain(MPI_Comm comm, std::array<int, 3> dims) : comm_(comm) {
  MPI_Comm_rank(comm, &rank_);
  MPI_Comm_size(comm, &size_);
  int d[3] = {dims[0], dims[1], dims[2]};
  for (int k = 0; k < 3; ++k)
    if (d[k] < 0) throw std::invalid_argument("domain decomposition: ranks per axis must be >= 0 (0 = automatic)");
  if (MPI_Dims_create(size_, 3, d) != MPI_SUCCESS || d[0] * d[1] * d[2] != size_)
    throw std::invalid_argument("domain decomposition " + std::to_string(dims[0]) + " x " + std::to_string(dims[1]) +
                                " x " + std::to_string(dims[2]) + " does not fit " + std::to_string(size_) + " ranks");
  dims_ = {d[0], d[1], d[2]};
  coords_ = {rank_ % dims_[0], (rank_ / dims_[0]) % dims_[1], rank_ / (dims_[0] * dims_[1])};
}

Vec3 Domain::lo(const Vec3& box) const {
  return {box.x * coords_[0] / dims_[0], box.y * coords_[1] / dims_[1], box.z * coords_[2] / dims_[2]};
}

Vec3 Domain::hi(const Vec3& box) const {
  return {box.x * (coords_[0] + 1) / dims_[0], box.y * (coords_[1] + 1) / dims_[1], box.z * (coords_[2] + 1) / dims_[2]};
}

int Domain::owner_of(const Vec3& x, const Vec3& box) const {
  std::array<int, 3> c;
  for (int d = 0; d < 3; ++d)
    c[d] = std::clamp(static_cast<int>(std::floor(x[d] / box[d] * dims_[d])), 0, dims_[d] - 1);
  return rank_of(c);
}

double Domain::sum(double v) const {
  if (parallel()) MPI_Allreduce(MPI_IN_PLACE, &v, 1, MPI_DOUBLE, MPI_SUM, comm_);
  return v;
}

long Domain::sum(long v) const {
  if (parallel()) MPI_Allreduce(MPI_IN_PLACE, &v, 1, MPI_LONG, MPI_SUM, comm_);
  return v;
}

double Domain::max(double v) const {
  if (parallel()) MPI_Allreduce(MPI_IN_PLACE, &v, 1, MPI_DOUBLE, MPI_MAX, comm_);
  return v;
}

void Domain::sum_in_place(double* v, int n) const {
  if (parallel()) MPI_Allreduce(MPI_IN_PLACE, v, n, MPI_DOUBLE, MPI_SUM, comm_);
}

}  // namespace rheodem
