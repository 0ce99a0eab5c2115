#pragma once
// All-to-all exchange of double buffers: send[r] goes to rank r; the result holds what every
// rank sent here, in rank order, with per-rank counts. Serial domains return send[0] as is.
// Integers travel bit-exactly through std::bit_cast.
#include <bit>
#include <cstdint>
#include <vector>

#include "parallel/domain.hpp"

namespace rheodem {

struct Received {
  std::vector<double> data;
  std::vector<int> count, offset;  // per source rank, in doubles
};

Received exchange(const Domain& dom, std::vector<std::vector<double>>& send);
// The same when every rank already knows how much it receives from each rank (halo refreshes
// between rebuilds): no count exchange, only the data.
Received exchange_known(const Domain& dom, std::vector<std::vector<double>>& send, const std::vector<int>& recv_count);

inline double pack_int(std::int64_t v) { return std::bit_cast<double>(v); }
inline std::int64_t unpack_int(double v) { return std::bit_cast<std::int64_t>(v); }

}  // namespace rheodem
