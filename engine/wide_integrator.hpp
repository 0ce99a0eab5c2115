#pragma once
// The integrator's main pass (Simulation::kick_drift_and_predict) 8 particles at a time with
// AVX-512, where the processor has it. On one core it was 7 % of an SS4096 step as scalar SSE2
// code on 24-byte Vec3s: about 40 arithmetic operations and 40 loads and stores per particle.
// Here 8 particles' x, v, w, v_half and w_half are three vectors each (their 24 doubles in a
// row); each particle's factor h/m (h/I) is spread over its three components, and the force and
// torque of 8 ForceTorque records are shuffled into the same layout. The arithmetic is the
// scalar pass's, operation for operation (the build has no fused multiply-adds), so the results
// are bitwise the same (tests/test_kernel_isa.cpp).
#include <cstddef>

#include "core/particles.hpp"
#include "core/vec3.hpp"

namespace rheodem {

// Whether this processor runs the 8-particle pass.
bool wide_integrator_available();

// For owned particles [first, last), 8 at a time: the half kick (deferred: two, the last step's
// final one too) from the forces, the drift, the prediction of v and w for this step's dashpots,
// and the forces reset to m g and no torque; as Simulation::kick_drift_and_predict. Returns the
// first particle not done (fewer than 8 left, for the caller's scalar loop).
template <bool deferred>
std::size_t kick_drift_and_predict_8(Particles& p, std::size_t first, std::size_t last, double h, double dt, const Vec3& gravity);

}  // namespace rheodem
