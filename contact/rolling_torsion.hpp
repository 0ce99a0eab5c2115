#pragma once
// Rolling and torsion resistance (Luding 2008): springs, dashpots and Coulomb limits acting
// on the relative rolling and twisting velocities of the contact. Each returns the torque on
// i; j receives minus that torque.
#include "contact/contact_geometry.hpp"
#include "core/contact_history.hpp"
#include "contact/contact_parameters.hpp"
#include "contact/normal_force.hpp"

namespace rheodem {

// The No* parts are recognised by ContactLaw (is_same) and not evaluated at all.
struct NoRolling {
  static constexpr bool lanes = true;
  struct Prepared {
    explicit Prepared(const ContactParams&) {}
  };
  static double elastic_energy(const ContactHistory&, const ContactParams&) { return 0; }
};
struct NoTorsion {
  static constexpr bool lanes = true;
  struct Prepared {
    explicit Prepared(const ContactParams&) {}
  };
  static double elastic_energy(const ContactHistory&, const ContactParams&) { return 0; }
};

// Spring, dashpot and Coulomb limit of one resistance, prepared once per force evaluation.
struct PreparedResistance {
  double k;
  Dashpot gamma;
  double mu;
  double neg_inv_k;  // -1/k (0 without a spring): the spring after slip, without a division
  bool has_spring;
  PreparedResistance(const ResistanceParams& r, DampingMode mode)
      : k(r.k), gamma(r.gamma, mode), mu(r.mu), neg_inv_k(r.k > 0 ? -1.0 / r.k : 0.0), has_spring(r.k > 0) {}
};

struct RollingSpring {
  static constexpr bool lanes = false;
  struct Prepared : PreparedResistance {
    explicit Prepared(const ContactParams& p) : PreparedResistance(p.rolling, p.damping) {}
  };
  static Vec3 torque(const ContactInput& c, double normal_force, ContactHistory& h, const Prepared& r) {
    const double a = c.a_eff();
    const Vec3 v_roll = -a * (cross(c.n, c.w_i) - cross(c.n, c.w_j));
    const double gamma = r.gamma(c.m_eff);
    Vec3 spring = project_to_tangent_plane(h.rolling_spring, c.n) + c.dt * v_roll;
    Vec3 f = -r.k * spring - gamma * v_roll;
    const double limit = r.mu * std::abs(normal_force);
    const double f2 = norm2(f);
    if (f2 > limit * limit) {
      f = (limit / std::sqrt(f2)) * f;
      spring = r.has_spring ? r.neg_inv_k * (f + gamma * v_roll) : Vec3{};
    }
    h.rolling_spring = spring;
    return a * cross(c.n, f);
  }
  static double elastic_energy(const ContactHistory& h, const ContactParams& p) {
    return 0.5 * p.rolling.k * norm2(h.rolling_spring);
  }
};

struct TorsionSpring {
  static constexpr bool lanes = false;
  struct Prepared : PreparedResistance {
    explicit Prepared(const ContactParams& p) : PreparedResistance(p.torsion, p.damping) {}
  };
  static Vec3 torque(const ContactInput& c, double normal_force, ContactHistory& h, const Prepared& o) {
    const double a = c.a_eff();
    const double v_twist = a * dot(c.n, c.w_i - c.w_j);
    const double gamma = o.gamma(c.m_eff);
    double spring = h.torsion_spring + c.dt * v_twist;
    double f = -o.k * spring - gamma * v_twist;
    const double limit = o.mu * std::abs(normal_force);
    if (std::abs(f) > limit) {
      f = f > 0 ? limit : -limit;
      spring = o.has_spring ? o.neg_inv_k * (f + gamma * v_twist) : 0.0;
    }
    h.torsion_spring = spring;
    return (a * f) * c.n;
  }
  static double elastic_energy(const ContactHistory& h, const ContactParams& p) {
    return 0.5 * p.torsion.k * h.torsion_spring * h.torsion_spring;
  }
};

}  // namespace rheodem
