#pragma once
// Tangential (sliding) friction parts.
#include "contact/contact_geometry.hpp"
#include "contact/contact_history.hpp"
#include "contact/contact_parameters.hpp"
#include "contact/normal_force.hpp"

namespace rheodem {

struct NoTangential {
  static Vec3 force(const ContactInput&, const Vec3&, double, ContactHistory&, const ContactParams&) {
    return {};
  }
  static double elastic_energy(const ContactHistory&, const ContactParams&) { return 0; }
};

// Linear spring with history, dashpot, Coulomb limit (static mu_s, dynamic mu_d).
// The spring is turned into the current tangent plane each step, then advanced by v_t dt;
// when the trial force exceeds mu_s |f_n| the force is set to mu_d |f_n| along it and the
// spring is shortened to be consistent with that force.
struct CoulombSpringTangential {
  static Vec3 force(const ContactInput& c, const Vec3& v_t, double normal_force,
                    ContactHistory& h, const ContactParams& p) {
    const TangentialParams& t = p.tangential;
    const double gamma = dashpot_coefficient(t.gamma, p.damping, c.m_eff);
    Vec3 spring = project_to_tangent_plane(h.tangential_spring, c.n) + c.dt * v_t;
    Vec3 f = -t.k * spring - gamma * v_t;
    const double f2 = norm2(f);
    const double fn = std::abs(normal_force);
    if (f2 > t.mu_s * t.mu_s * fn * fn) {
      const double fmag = std::sqrt(f2);
      f = (t.mu_d * fn / fmag) * f;
      spring = t.k > 0 ? (-1.0 / t.k) * (f + gamma * v_t) : Vec3{};
    }
    h.tangential_spring = spring;
    return f;
  }
  static double elastic_energy(const ContactHistory& h, const ContactParams& p) {
    return 0.5 * p.tangential.k * norm2(h.tangential_spring);
  }
};

}  // namespace rheodem
