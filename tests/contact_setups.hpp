#pragma once
// Contact laws and stress-control settings that several tests share: written once here so
// that a test states only what it changes (the stiffness, the restitution, the friction).
#include <cmath>
#include <numbers>

#include "boundaries/stress_control.hpp"
#include "contact/parameter_helpers.hpp"
#include "core/particles.hpp"

namespace rheodem::test {

// Reduced mass of two equal spheres of radius r and density rho.
inline double pair_mass(double radius, double density) { return 0.5 * sphere_mass(radius, density); }

// Duration of an undamped linear contact of stiffness k between masses of reduced mass m_eff.
inline double undamped_contact_time(double k, double m_eff) { return std::numbers::pi * std::sqrt(m_eff / k); }

// Linear spring k, a constant dashpot giving restitution e for the reduced mass m_eff, and the
// tangential spring and dashpot at Table 1's ratio 0.286 of the normal ones, with Coulomb
// friction mu (static = dynamic); no rolling or torsion resistance.
inline ContactParams linear_contact(double k, double restitution, double m_eff, double friction) {
  ContactParams cp;
  cp.normal.k1 = cp.normal.k2max = k;
  cp.normal.gamma = dashpot_for_restitution(k, restitution, m_eff);
  cp.tangential = {0.286 * k, 0.286 * cp.normal.gamma, friction, friction};
  return cp;
}

// sigma_yy held at `target` under shear at `rate`, the box's strain rate limited to `rate`;
// the default gains; contact stiffness k, diameter d, contact time t_c set the law's scales.
inline StressControlParams shear_stress_control(double target, double rate, double k, double d, double tc) {
  StressControlParams sc;
  sc.target = target;
  sc.shear_rate = rate;
  sc.max_rate = rate;
  sc.stiffness = k;
  sc.diameter = d;
  sc.contact_time = tc;
  return sc;
}

}  // namespace rheodem::test
