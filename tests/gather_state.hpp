#pragma once
// For the 2-rank tests: every rank's owned particles gathered on every rank, by global id, so
// a parallel run can be compared with a serial one particle by particle. Collective over the
// domain's ranks, MPI ranks or the members of a thread team alike (parallel/exchange.hpp).
#include <gtest/gtest.h>
#include <array>
#include <cstdint>
#include <map>
#include <vector>

#include "engine/simulation.hpp"
#include "parallel/exchange.hpp"

namespace rheodem::test {

// Position and velocity of every owned particle by global id (a particle owned twice fails).
inline std::map<std::int64_t, std::array<double, 6>> gather_state(const Simulation& sim) {
  const Particles& p = sim.particles();
  std::vector<double> mine;
  for (std::size_t i = 0; i < p.n_owned; ++i)
    mine.insert(mine.end(), {double(p.id[i]), p.x[i].x, p.x[i].y, p.x[i].z, p.v[i].x, p.v[i].y, p.v[i].z});
  std::vector<std::vector<double>> to_every_rank(static_cast<std::size_t>(sim.domain().size()), mine);
  const std::vector<double> all = exchange(sim.domain(), to_every_rank).data;
  std::map<std::int64_t, std::array<double, 6>> out;
  for (std::size_t k = 0; k < all.size(); k += 7) {
    const auto id = static_cast<std::int64_t>(all[k]);
    EXPECT_EQ(out.count(id), 0u) << "particle " << id << " owned twice";
    out[id] = {all[k + 1], all[k + 2], all[k + 3], all[k + 4], all[k + 5], all[k + 6]};
  }
  return out;
}

}  // namespace rheodem::test
