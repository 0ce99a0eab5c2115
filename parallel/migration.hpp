#pragma once
// Migration: owned particles whose position lies in another rank's sub-box move there with
// all their state, their last forces (the next half kick needs them) and their stashed
// contact histories. Called at neighbour-list rebuilds, with no ghosts present.
#include "core/particles.hpp"
#include "parallel/domain.hpp"

namespace rheodem {

// Returns the number of particles that left this rank.
std::size_t migrate(Particles& p, const Domain& dom, const Vec3& box);

// Keeps only the particles this rank owns (a scene built identically on every rank).
void keep_owned(Particles& p, const Domain& dom, const Vec3& box);

}  // namespace rheodem
