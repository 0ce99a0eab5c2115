#pragma once
// For the 2-rank tests: every rank's owned particles gathered on every rank, by global id, so
// a parallel run can be compared with a serial one particle by particle.
#include <gtest/gtest.h>
#include <mpi.h>

#include <array>
#include <cstdint>
#include <map>
#include <vector>

#include "engine/simulation.hpp"

namespace rheodem::test {

// Position and velocity of every owned particle by global id (a particle owned twice fails).
inline std::map<std::int64_t, std::array<double, 6>> gather_state(const Simulation& sim) {
  const Particles& p = sim.particles();
  std::vector<double> mine;
  for (std::size_t i = 0; i < p.n_owned; ++i)
    mine.insert(mine.end(), {double(p.id[i]), p.x[i].x, p.x[i].y, p.x[i].z, p.v[i].x, p.v[i].y, p.v[i].z});
  std::vector<double> all = mine;
  if (sim.domain().parallel()) {
    int n = static_cast<int>(mine.size()), size = sim.domain().size();
    std::vector<int> counts(size), offsets(size);
    MPI_Allgather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, sim.domain().comm());
    int total = 0;
    for (int r = 0; r < size; ++r) { offsets[r] = total; total += counts[r]; }
    all.resize(total);
    MPI_Allgatherv(mine.data(), n, MPI_DOUBLE, all.data(), counts.data(), offsets.data(), MPI_DOUBLE,
                   sim.domain().comm());
  }
  std::map<std::int64_t, std::array<double, 6>> out;
  for (std::size_t k = 0; k < all.size(); k += 7) {
    const auto id = static_cast<std::int64_t>(all[k]);
    EXPECT_EQ(out.count(id), 0u) << "particle " << id << " owned twice";
    out[id] = {all[k + 1], all[k + 2], all[k + 3], all[k + 4], all[k + 5], all[k + 6]};
  }
  return out;
}

}  // namespace rheodem::test
