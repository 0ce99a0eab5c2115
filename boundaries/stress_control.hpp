#pragma once
// Stress control: holds a normal stress at a target by letting box lengths breathe.
//
// Law (proportional-integral in the relative stress error, normalised by the stiffness):
//   e(t)      = (sigma(t) - sigma_target) / sigma_target
//   rate(t)   = (gain_p * e + gain_i * integral(e dt) / t_c) * (sigma_target * d / k) / t_c
//               + gain_shear * e * gamma_dot
//   L(t + dt) = L(t) * (1 + clamp(rate, -max_rate, max_rate) * dt)
// sigma_target d / k = p* is the relative overlap, so (p*/t_c) is the strain rate at which
// contacts change their force by the target itself in one contact time: with that scale one
// dimensionless gain works across p*. The box responds with d sigma / d strain = B ~ k/d, so
// the relaxation time is ~ t_c / (gain_p B d / k), independent of p*.
// Measured (tests/test_simple_shear.cpp, bench/stress_control_gains): gains 0.005 to 10 are
// stable at p* = 0.01, I = 0.01; a P -> 2P step settles in ~40 t_c at gain 0.4 with ~3 %
// overshoot; an integral gain of 0.05 overshoots by ~23 %, so the default has none. Default
// gain 0.2; the rate limit (default |L'/L| <= gamma_dot) only bounds the start-up transient.
// In the collisional regime (I >~ 0.1) the stress no longer comes from contact stiffness but
// from collisions, d sigma / d strain << k/d, and the stiffness-scaled term alone responds far
// too slowly (sigma_yy was 47 % above target at I = 0.3, 0.4 % with gain_shear = 1). The
// shear-rate term responds on the time scale of the flow itself, 1/gamma_dot, and is
// negligible at low I. With the defaults, sigma_yy holds its target within 1 % (within the
// standard error) from I = 1e-4 to 0.3 and p* = 0.0025 to 0.1 (docs/simple_shear.md).
#include <array>

#include "engine/simulation.hpp"

namespace rheodem {

struct StressControlParams {
  double target = 0;         // target stress (compressive positive)
  double gain_p = 0.2;       // proportional gain (dimensionless)
  double gain_i = 0.0;       // integral gain (dimensionless)
  double gain_shear = 1.0;   // gain on the shear-rate scale (collisional regime)
  double shear_rate = 0;     // gamma_dot of the scene
  double max_rate = 0;       // limit on |L'/L| (1/time); 0 = no limit
  double stiffness = 0;      // k (loading)
  double diameter = 0;       // mean particle diameter d
  double contact_time = 0;   // t_c of the mean pair
};

class StressControl : public BoundaryControl {
 public:
  enum class Mode { yy, isotropic };  // control sigma_yy through L_y, or p through all lengths
  StressControl(StressControlParams p, Mode mode) : p_(p), mode_(mode) {}

  void apply(Simulation& sim, double dt) override;
  bool needs_stress_every_step() const override { return true; }

  double last_error() const { return last_error_; }
  double integral() const { return integral_; }
  void set_target(double t) { p_.target = t; }
  const StressControlParams& params() const { return p_; }
  // Checkpoint/restart: the controller's memory.
  void restore(double integral, double last_error) { integral_ = integral; last_error_ = last_error; }

 private:
  StressControlParams p_;
  Mode mode_;
  double integral_ = 0;
  double last_error_ = 0;
};

}  // namespace rheodem
