#pragma once
// Rolling and torsion resistance (Luding 2008): springs, dashpots and Coulomb limits acting
// on the relative rolling and twisting velocities of the contact. Each returns the torque on
// i; j receives minus that torque.
#include "contact/contact_geometry.hpp"
#include "contact/contact_history.hpp"
#include "contact/contact_parameters.hpp"
#include "contact/normal_force.hpp"

namespace rheodem {

struct NoRolling {
  static Vec3 torque(const ContactInput&, double, ContactHistory&, const ContactParams&) { return {}; }
  static double elastic_energy(const ContactHistory&, const ContactParams&) { return 0; }
};
struct NoTorsion {
  static Vec3 torque(const ContactInput&, double, ContactHistory&, const ContactParams&) { return {}; }
  static double elastic_energy(const ContactHistory&, const ContactParams&) { return 0; }
};

struct RollingSpring {
  static Vec3 torque(const ContactInput& c, double normal_force, ContactHistory& h,
                     const ContactParams& p) {
    const ResistanceParams& r = p.rolling;
    const double a = c.a_eff();
    const Vec3 v_roll = -a * (cross(c.n, c.w_i) - cross(c.n, c.w_j));
    const double gamma = dashpot_coefficient(r.gamma, p.damping, c.m_eff);
    Vec3 spring = project_to_tangent_plane(h.rolling_spring, c.n) + c.dt * v_roll;
    Vec3 f = -r.k * spring - gamma * v_roll;
    const double limit = r.mu * std::abs(normal_force);
    const double f2 = norm2(f);
    if (f2 > limit * limit) {
      f = (limit / std::sqrt(f2)) * f;
      spring = r.k > 0 ? (-1.0 / r.k) * (f + gamma * v_roll) : Vec3{};
    }
    h.rolling_spring = spring;
    return a * cross(c.n, f);
  }
  static double elastic_energy(const ContactHistory& h, const ContactParams& p) {
    return 0.5 * p.rolling.k * norm2(h.rolling_spring);
  }
};

struct TorsionSpring {
  static Vec3 torque(const ContactInput& c, double normal_force, ContactHistory& h,
                     const ContactParams& p) {
    const ResistanceParams& o = p.torsion;
    const double a = c.a_eff();
    const double v_twist = a * dot(c.n, c.w_i - c.w_j);
    const double gamma = dashpot_coefficient(o.gamma, p.damping, c.m_eff);
    double spring = h.torsion_spring + c.dt * v_twist;
    double f = -o.k * spring - gamma * v_twist;
    const double limit = o.mu * std::abs(normal_force);
    if (std::abs(f) > limit) {
      f = f > 0 ? limit : -limit;
      spring = o.k > 0 ? -(f + gamma * v_twist) / o.k : 0.0;
    }
    h.torsion_spring = spring;
    return (a * f) * c.n;
  }
  static double elastic_energy(const ContactHistory& h, const ContactParams& p) {
    return 0.5 * p.torsion.k * h.torsion_spring * h.torsion_spring;
  }
};

}  // namespace rheodem
