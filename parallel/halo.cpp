#include "parallel/halo.hpp"

namespace rheodem {

void Halo::reverse_add(std::vector<double>& values, const Domain& dom) const {
  const int me = dom.rank(), n_ranks = dom.size();
  const std::size_t n0 = values.size() - n_ghosts_;
  std::vector<std::vector<double>> out(n_ranks);
  Received in;
  if (dom.parallel()) {
    for (int r = 0; r < n_ranks; ++r)
      if (r != me)
        out[r].assign(values.begin() + n0 + recv_first_[r], values.begin() + n0 + recv_first_[r] + recv_count_[r]);
    in = exchange(dom, out);
  }
  for (int r = 0; r < n_ranks; ++r)
    for (std::size_t k = 0; k < send_[r].size(); ++k)
      values[send_[r][k].local] += r == me ? values[n0 + recv_first_[me] + k] : in.data[in.offset[r] + k];
}

void Halo::forward_copy(std::vector<double>& values, const Domain& dom) const {
  const int me = dom.rank(), n_ranks = dom.size();
  const std::size_t n0 = values.size() - n_ghosts_;
  for (std::size_t k = 0; k < send_[me].size(); ++k) values[n0 + recv_first_[me] + k] = values[send_[me][k].local];
  if (!dom.parallel()) return;
  std::vector<std::vector<double>> out(n_ranks);
  for (int r = 0; r < n_ranks; ++r)
    if (r != me)
      for (const Entry& e : send_[r]) out[r].push_back(values[e.local]);
  const Received in = exchange(dom, out);
  for (int r = 0; r < n_ranks; ++r)
    if (r != me)
      for (int k = 0; k < recv_count_[r]; ++k) values[n0 + recv_first_[r] + k] = in.data[in.offset[r] + k];
}

}  // namespace rheodem
