#pragma once
// Normal force parts. Each returns the signed normal force magnitude on i along n
// (positive = repulsive), dashpot included, and can report its stored elastic energy.
#include <algorithm>

#include "contact/contact_geometry.hpp"
#include "contact/contact_history.hpp"
#include "contact/contact_parameters.hpp"

namespace rheodem {

inline double dashpot_coefficient(double gamma, DampingMode mode, double m_eff) {
  return mode == DampingMode::mass_scaled ? gamma * m_eff : gamma;
}

// Linear spring-dashpot: f_n = k delta + gamma * (approach speed).
struct LinearNormal {
  static double force(const ContactInput& c, ContactHistory&, const ContactParams& p) {
    const double approach = -dot(c.v_rel, c.n);
    return p.normal.k1 * c.overlap +
           dashpot_coefficient(p.normal.gamma, p.damping, c.m_eff) * approach;
  }
  static double elastic_energy(const ContactInput& c, const ContactHistory&, const ContactParams& p) {
    return 0.5 * p.normal.k1 * c.overlap * c.overlap;
  }
};

// Luding (2008) piecewise-linear elasto-plastic (hysteretic) normal law.
// Loading follows k1 delta; unloading and reloading follow k2 (delta - delta0) with
// k2 growing linearly with the maximal overlap from k1 to k2max, and delta0 the plastic
// overlap (1 - k1/k2) delta_max; tension is bounded by the cohesive branch -kc delta.
struct HystereticNormal {
  struct Branch { double k2, delta0; };

  static Branch unloading_branch(double max_overlap, double a_eff, const NormalParams& p) {
    const double delta_star = p.k2max / (p.k2max - p.k1) * p.phi_f * 2.0 * a_eff;
    const double k2 = max_overlap >= delta_star
                          ? p.k2max
                          : p.k1 + (p.k2max - p.k1) * max_overlap / delta_star;
    return {k2, (1.0 - p.k1 / k2) * max_overlap};
  }

  static double spring_force(double delta, double max_overlap, double a_eff, const NormalParams& p) {
    const Branch b = unloading_branch(max_overlap, a_eff, p);
    double f = b.k2 * (delta - b.delta0);
    f = std::min(f, p.k1 * delta);   // the loading branch bounds the force from above
    f = std::max(f, -p.kc * delta);  // the cohesive branch from below
    return f;
  }

  static double force(const ContactInput& c, ContactHistory& h, const ContactParams& p) {
    h.max_overlap = std::max(h.max_overlap, c.overlap);
    const double approach = -dot(c.v_rel, c.n);
    return spring_force(c.overlap, h.max_overlap, c.a_eff(), p.normal) +
           dashpot_coefficient(p.normal.gamma, p.damping, c.m_eff) * approach;
  }

  // Energy recoverable by unloading from the current state (the elastic part).
  static double elastic_energy(const ContactInput& c, const ContactHistory& h, const ContactParams& p) {
    const Branch b = unloading_branch(h.max_overlap, c.a_eff(), p.normal);
    const double d = std::max(0.0, c.overlap - b.delta0);
    return 0.5 * b.k2 * d * d;
  }
};

}  // namespace rheodem
