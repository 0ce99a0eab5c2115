#pragma once
// Tangential (sliding) friction parts.
#include "contact/contact_geometry.hpp"
#include "contact/contact_history.hpp"
#include "contact/contact_parameters.hpp"
#include "contact/normal_force.hpp"

namespace rheodem {

struct NoTangential {
  static constexpr bool lanes = true;
  struct Prepared {
    explicit Prepared(const ContactParams&) {}
  };
  static double elastic_energy(const ContactHistory&, const ContactParams&) { return 0; }
};

// Linear spring with history, dashpot, Coulomb limit (static mu_s, dynamic mu_d).
// The spring is turned into the current tangent plane each step, then advanced by v_t dt;
// when the trial force exceeds mu_s |f_n| the force is set to mu_d |f_n| along it and the
// spring is shortened to be consistent with that force.
struct CoulombSpringTangential {
  static constexpr bool lanes = true;
  struct Prepared {
    double k;
    Dashpot gamma;
    double mu_s2;      // mu_s^2: the Coulomb test compares squares, no sqrt for sticking contacts
    double mu_d;
    double neg_inv_k;  // -1/k (0 without a spring): the spring after slip, without a division
    bool has_spring;
    explicit Prepared(const ContactParams& p)
        : k(p.tangential.k), gamma(p.tangential.gamma, p.damping),
          mu_s2(p.tangential.mu_s * p.tangential.mu_s), mu_d(p.tangential.mu_d),
          neg_inv_k(p.tangential.k > 0 ? -1.0 / p.tangential.k : 0.0), has_spring(p.tangential.k > 0) {}
  };

  // Written for one contact (R = double) or two (R = Lanes): the slip update is computed when
  // any lane slips and chosen per lane, which for one contact is just the branch.
  template <class R, class History>
  RHEODEM_INLINE static VecOf<R> force(const ContactInputT<R>& c, const VecOf<R>& v_t, const R& normal_force,
                        History& h, const Prepared& t) {
    const R gamma = t.gamma(c.m_eff);
    VecOf<R> spring = project_to_tangent_plane<R>(h.tangential_spring, c.n) + c.dt * v_t;
    VecOf<R> f = -t.k * spring - gamma * v_t;
    const R f2 = norm2(f);
    const R fn = magnitude(normal_force);
    const MaskOf<R> slip = f2 > t.mu_s2 * fn * fn;
    if (any(slip)) {
      // mu_d fn / |f| as mu_d fn |f| (1/|f|^2): the sqrt and the division run in parallel.
      // (A sticking lane divides by 1 instead of a possibly zero |f|^2; its result is dropped.)
      const R f2_slip = select(slip, f2, splat<R>(1.0));
      const VecOf<R> f_slip = (t.mu_d * fn * (square_root(f2_slip) * (1.0 / f2_slip))) * f;
      const VecOf<R> spring_slip = t.has_spring ? t.neg_inv_k * (f_slip + gamma * v_t) : VecOf<R>{};
      f = select(slip, f_slip, f);
      spring = select(slip, spring_slip, spring);
    }
    h.tangential_spring = spring;
    return f;
  }
  static Vec3 force(const ContactInput& c, const Vec3& v_t, double normal_force,
                    ContactHistory& h, const ContactParams& p) {
    return force(c, v_t, normal_force, h, Prepared(p));
  }
  static double elastic_energy(const ContactHistory& h, const ContactParams& p) {
    return 0.5 * p.tangential.k * norm2(h.tangential_spring);
  }
};

}  // namespace rheodem
