#pragma once
// Tangential (sliding) friction parts.
#include "contact/contact_geometry.hpp"
#include "core/contact_history.hpp"
#include "contact/contact_parameters.hpp"
#include "contact/normal_force.hpp"

namespace rheodem {

struct NoTangential {
  static constexpr bool lanes = true;
  struct Prepared {
    explicit Prepared(const ContactParams&) {}
  };
  template <class R> struct Trial {};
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

  // In two stages, so that the force kernel can run the first for a block of contacts before
  // the second (see ContactLaw::start): trial() turns and advances the spring and makes the
  // Coulomb test; finish() cuts a slipping contact back to mu_d |f_n| and stores the spring.
  // Written for one contact (R = double) or two (R = Lanes): the slip update is computed when
  // any lane slips and chosen per lane, which for one contact is just the branch.
  template <class R>
  struct Trial {
    VecOf<R> f;        // trial force
    VecOf<R> spring;   // the spring turned and advanced by v_t dt, kept while sticking
    VecOf<R> damping;  // gamma v_t
    R f2{};            // |f|^2
    R limit{};         // mu_d |f_n|
    MaskOf<R> slip{};  // |f| > mu_s |f_n|
  };

  template <class R, class History>
  RHEODEM_INLINE static Trial<R> trial(const ContactInputT<R>& c, const VecOf<R>& v_t, const R& normal_force,
                                       History& h, const Prepared& t) {
    Trial<R> tr;
    const R gamma = t.gamma(c.m_eff);
    const VecOf<R> turned = project_to_tangent_plane<R>(h.tangential_spring, c.n);
    tr.spring = turned + c.dt * v_t;
    // The trial force -k spring - gamma v_t, as -k turned - (k dt + gamma) v_t: equal up to
    // round-off, and one operation shorter on the critical path (spring is not waited for).
    tr.f = -t.k * turned - (t.k * c.dt + gamma) * v_t;
    tr.damping = gamma * v_t;
    tr.f2 = norm2(tr.f);
    const R fn = magnitude(normal_force);
    tr.slip = tr.f2 > t.mu_s2 * fn * fn;
    tr.limit = t.mu_d * fn;
    return tr;
  }

  template <class R, class History>
  RHEODEM_INLINE static VecOf<R> finish(const Trial<R>& tr, History& h, const Prepared& t) {
    VecOf<R> f = tr.f, spring = tr.spring;
    if (any(tr.slip)) {
      // mu_d fn / |f| as mu_d fn |f| (1/|f|^2): the sqrt and the division run in parallel.
      // (A sticking lane divides by 1 instead of a possibly zero |f|^2; its result is dropped.)
      const R f2_slip = select(tr.slip, tr.f2, splat<R>(1.0));
      const VecOf<R> f_slip = (tr.limit * (square_root(f2_slip) * (1.0 / f2_slip))) * f;
      const VecOf<R> spring_slip = t.has_spring ? t.neg_inv_k * (f_slip + tr.damping) : VecOf<R>{};
      f = select(tr.slip, f_slip, f);
      spring = select(tr.slip, spring_slip, spring);
    }
    h.tangential_spring = spring;
    return f;
  }

  template <class R, class History>
  RHEODEM_INLINE static VecOf<R> force(const ContactInputT<R>& c, const VecOf<R>& v_t, const R& normal_force,
                                       History& h, const Prepared& t) {
    return finish(trial(c, v_t, normal_force, h, t), h, t);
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
