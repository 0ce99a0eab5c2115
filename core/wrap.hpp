#pragma once
// Brings every owned particle back into the cell, with everything that is stored in the frame
// of its position. Across a wedge face the particle is rotated, and so is its spin and every
// contact history it carries.
//
// Which frame a stored spring lives in: a pair's history is stored with the particle of lower
// global id (i), as seen from i, with i at its own position and the partner j wherever its copy
// near i is (j itself, or a rotated image of j). The springs are therefore vectors of i's frame
// (a pair of two owned particles is evaluated at either, in the frame they share; the stash
// turns it to i's view, NeighborList::stash_histories). When i is wrapped by a rotation R, the contact is seen from then on from R x_i,
// with the partner's copy rotated by R too: the springs turn with i (R xi). When j is wrapped,
// i's frame does not change (the contact just uses another copy of j): nothing to do.
// Histories are stashed in Particles::history_store before wrapping (Simulation::rebuild), so
// the stored entries of particle i are exactly the springs of the pairs owned by i, including
// wall contacts that a WallContributor stashed there.
#include "core/periodic_cell.hpp"
#include "core/particles.hpp"

namespace rheodem {

// Rotates the vectors of a contact history by k * opening about z.
ContactHistory rotated(const ContactHistory& h, const PeriodicCell& cell, int k);

// Wraps x and v (and the predictor's v_half) of all owned particles; in a wedge also rotates
// w (and w_half), the last force and torque and the stashed histories.
void wrap_owned(Particles& p, const PeriodicCell& cell);

}  // namespace rheodem
