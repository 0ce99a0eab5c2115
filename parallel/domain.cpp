#include "parallel/domain.hpp"

#include "parallel/exchange.hpp"
#include "parallel/thread_team.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace rheodem {

Domain::Domain(MPI_Comm comm, std::array<int, 3> dims, bool balancing, bool shared_memory_halo, bool by_time)
    : comm_(comm), balancing_(balancing), by_time_(by_time), shared_memory_halo_(shared_memory_halo) {
  MPI_Comm_rank(comm, &rank_);
  MPI_Comm_size(comm, &size_);
  int d[3] = {dims[0], dims[1], dims[2]};
  for (int k = 0; k < 3; ++k)
    if (d[k] < 0) throw std::invalid_argument("domain decomposition: ranks per axis must be >= 0 (0 = automatic)");
  // MPI_Dims_create aborts the job (MPI's default error handler) on a grid that does not fit.
  if (grid_for(size_, dims).empty() || MPI_Dims_create(size_, 3, d) != MPI_SUCCESS || d[0] * d[1] * d[2] != size_)
    throw std::invalid_argument("domain decomposition " + std::to_string(dims[0]) + " x " + std::to_string(dims[1]) +
                                " x " + std::to_string(dims[2]) + " does not fit " + std::to_string(size_) + " ranks");
  set_grid({d[0], d[1], d[2]});
}

// MPI_Dims_create's choice without MPI: the free (0) axes get the prime factors of what the
// fixed ones leave, the largest first, each to the free axis with the smallest product so far;
// then the free axes in non-increasing order. Empty when the fixed axes do not divide n.
std::vector<int> Domain::grid_for(int n, std::array<int, 3> dims) {
  int rest = n;
  std::vector<int> free_axes;
  for (int k = 0; k < 3; ++k) {
    if (dims[k] < 0) return {};
    if (dims[k] == 0) {
      free_axes.push_back(k);
      dims[k] = 1;
    } else if (rest % dims[k] != 0) {
      return {};
    } else {
      rest /= dims[k];
    }
  }
  if (free_axes.empty()) return rest == 1 ? std::vector<int>(dims.begin(), dims.end()) : std::vector<int>{};
  std::vector<int> factors;
  for (int f = 2; rest > 1; ++f)
    while (rest % f == 0) {
      factors.push_back(f);
      rest /= f;
    }
  for (auto f = factors.rbegin(); f != factors.rend(); ++f) {
    int smallest = free_axes[0];
    for (int k : free_axes)
      if (dims[k] < dims[smallest]) smallest = k;
    dims[smallest] *= *f;
  }
  std::vector<int> free_dims;
  for (int k : free_axes) free_dims.push_back(dims[k]);
  std::sort(free_dims.rbegin(), free_dims.rend());
  for (std::size_t a = 0; a < free_axes.size(); ++a) dims[free_axes[a]] = free_dims[a];
  return {dims[0], dims[1], dims[2]};
}

Domain::Domain(std::shared_ptr<ThreadTeam> team, int member, std::array<int, 3> dims, bool balancing, bool by_time)
    : team_(std::move(team)), balancing_(balancing), by_time_(by_time) {
  if (!team_) throw std::invalid_argument("domain decomposition: no thread team");
  size_ = team_->size();
  rank_ = member;
  if (member < 0 || member >= size_)
    throw std::invalid_argument("domain decomposition: member " + std::to_string(member) + " of a team of " +
                                std::to_string(size_));
  const std::vector<int> d = grid_for(size_, dims);
  if (d.empty())
    throw std::invalid_argument("domain decomposition " + std::to_string(dims[0]) + " x " + std::to_string(dims[1]) +
                                " x " + std::to_string(dims[2]) + " does not fit " + std::to_string(size_) +
                                " threads");
  set_grid({d[0], d[1], d[2]});
}

void Domain::set_grid(std::array<int, 3> d) {
  dims_ = d;
  coords_ = {rank_ % dims_[0], (rank_ / dims_[0]) % dims_[1], rank_ / (dims_[0] * dims_[1])};
  for (int k = 0; k < 3; ++k) split_equally(k);
}

void Domain::split_equally(int d) {
  planes_[d].resize(dims_[d] + 1);
  for (int s = 0; s <= dims_[d]; ++s) planes_[d][s] = static_cast<double>(s) / dims_[d];
}

Vec3 Domain::lo(const Vec3& box) const {
  return {box.x * planes_[0][coords_[0]], box.y * planes_[1][coords_[1]], box.z * planes_[2][coords_[2]]};
}

Vec3 Domain::hi(const Vec3& box) const {
  return {box.x * planes_[0][coords_[0] + 1], box.y * planes_[1][coords_[1] + 1], box.z * planes_[2][coords_[2] + 1]};
}

int Domain::owner_of(const Vec3& x, const Vec3& box) const {
  return rank_of({slab_of(x.x / box.x, 0), slab_of(x.y / box.y, 1), slab_of(x.z / box.z, 2)});
}

// A histogram of the coordinate along each split axis (counts, or weights, summed over ranks;
// counts of 1 are exact in doubles); each plane goes where the cumulative count reaches its
// share, interpolated within its bin, then is held min_width clear of its neighbours (an equal
// split when the box is too short for that).
void Domain::balance(const std::vector<Vec3>& x, std::size_t n, const Vec3& box, double min_width, double weight) {
  if (!balancing_ || !parallel()) return;
  constexpr int kBins = 512;
  for (int d = 0; d < 3; ++d) {
    if (dims_[d] == 1) continue;
    std::vector<double> count(kBins, 0.0);
    for (std::size_t i = 0; i < n; ++i)
      count[std::clamp(static_cast<int>(std::floor(x[i][d] / box[d] * kBins)), 0, kBins - 1)] += weight;
    sum_in_place(count.data(), kBins);
    double total = 0;
    for (double c : count) total += c;
    const int slabs = dims_[d];
    const double gap = min_width / box[d];
    std::vector<double>& plane = planes_[d];
    if (total == 0 || gap * slabs > 1) {
      split_equally(d);
      continue;
    }
    double below = 0;  // particles in the bins before b
    int b = 0;
    for (int s = 1; s < slabs; ++s) {
      const double share = total * s / slabs;
      while (b < kBins - 1 && below + count[b] < share) below += count[b++];
      const double within = count[b] > 0 ? (share - below) / count[b] : 0.0;
      plane[s] = (b + std::clamp(within, 0.0, 1.0)) / kBins;
    }
    // At least `gap` between neighbouring planes: forward from 0, then back from 1.
    for (int s = 1; s < slabs; ++s) plane[s] = std::max(plane[s], plane[s - 1] + gap);
    for (int s = slabs - 1; s >= 1; --s) plane[s] = std::min(plane[s], plane[s + 1] - gap);
  }
}

double Domain::sum(double v) const {
  if (team_) team_->sum_in_place(rank_, &v, 1);
  else if (parallel()) MPI_Allreduce(MPI_IN_PLACE, &v, 1, MPI_DOUBLE, MPI_SUM, comm_);
  return v;
}

long Domain::sum(long v) const {
  if (team_) team_->sum_in_place(rank_, &v, 1);
  else if (parallel()) MPI_Allreduce(MPI_IN_PLACE, &v, 1, MPI_LONG, MPI_SUM, comm_);
  return v;
}

double Domain::max(double v) const {
  if (team_) team_->max_in_place(rank_, &v, 1);
  else if (parallel()) MPI_Allreduce(MPI_IN_PLACE, &v, 1, MPI_DOUBLE, MPI_MAX, comm_);
  return v;
}

void Domain::sum_in_place(double* v, int n) const {
  if (team_) team_->sum_in_place(rank_, v, n);
  else if (parallel()) MPI_Allreduce(MPI_IN_PLACE, v, n, MPI_DOUBLE, MPI_SUM, comm_);
}

void Domain::sum_in_place(long* v, int n) const {
  if (team_) team_->sum_in_place(rank_, v, n);
  else if (parallel()) MPI_Allreduce(MPI_IN_PLACE, v, n, MPI_LONG, MPI_SUM, comm_);
}

void Domain::sum_in_place(unsigned long long* v, int n) const {
  if (team_) team_->sum_in_place(rank_, v, n);
  else if (parallel()) MPI_Allreduce(MPI_IN_PLACE, v, n, MPI_UNSIGNED_LONG_LONG, MPI_SUM, comm_);
}

void Domain::max_in_place(int* v, int n) const {
  if (team_) team_->max_in_place(rank_, v, n);
  else if (parallel()) MPI_Allreduce(MPI_IN_PLACE, v, n, MPI_INT, MPI_MAX, comm_);
}

void Domain::sum_and_max_in_place(double* v, int n_sum, int n_max) const {
  if (team_) {
    team_->sum_and_max_in_place(rank_, v, n_sum, n_max);
    return;
  }
  if (!parallel()) return;
  const int n = n_sum + n_max;
  static thread_local std::vector<double> all;  // reused: a step's reduction allocates nothing
  all.resize(static_cast<std::size_t>(n) * size_);
  MPI_Allgather(v, n, MPI_DOUBLE, all.data(), n, MPI_DOUBLE, comm_);
  std::copy(all.begin(), all.begin() + n, v);
  for (int r = 1; r < size_; ++r)
    for (int k = 0; k < n; ++k) {
      const double x = all[static_cast<std::size_t>(r) * n + k];
      v[k] = k < n_sum ? v[k] + x : std::max(v[k], x);
    }
}

int Domain::min(int v) const {
  if (team_) team_->min_in_place(rank_, &v, 1);
  else if (parallel()) MPI_Allreduce(MPI_IN_PLACE, &v, 1, MPI_INT, MPI_MIN, comm_);
  return v;
}

void Domain::broadcast(std::string& s, int root) const {
  if (team_) {
    team_->broadcast(rank_, s, root);
  } else if (parallel()) {
    broadcast_string(s, root, comm_);
  }
}

}  // namespace rheodem
