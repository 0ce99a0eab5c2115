#pragma once
// Normal force parts. Each returns the signed normal force magnitude on i along n
// (positive = repulsive), dashpot included, and can report its stored elastic energy.
#include <algorithm>

#include "contact/contact_geometry.hpp"
#include "core/contact_history.hpp"
#include "contact/contact_parameters.hpp"

namespace rheodem {

inline double dashpot_coefficient(double gamma, DampingMode mode, double m_eff) {
  return mode == DampingMode::mass_scaled ? gamma * m_eff : gamma;
}

// A dashpot coefficient with its damping mode decoded once per force evaluation instead of
// once per pair; gives exactly dashpot_coefficient(gamma, mode, m_eff).
struct Dashpot {
  double gamma = 0;
  bool mass_scaled = false;
  Dashpot(double g, DampingMode mode) : gamma(g), mass_scaled(mode == DampingMode::mass_scaled) {}
  template <class R>
  R operator()(const R& m_eff) const { return mass_scaled ? gamma * m_eff : splat<R>(gamma); }
};

// Each part has a Prepared form of its parameters, built once per force evaluation (see
// ContactLaw::Prepared): constants such as 1/k are hoisted out of the pair loop there. The
// overloads taking ContactParams build it on the fly (tests, one-off evaluations).
// `lanes`: the part is written for any real type (contact_geometry.hpp), so the kernel may
// evaluate two contacts at once; the others take one ContactInput at a time.

// Linear spring-dashpot: f_n = k delta + gamma * (approach speed).
struct LinearNormal {
  static constexpr bool lanes = true;
  static constexpr bool has_history = false;  // keeps nothing between steps
  struct Prepared {
    double k1;
    Dashpot gamma;
    explicit Prepared(const ContactParams& p) : k1(p.normal.k1), gamma(p.normal.gamma, p.damping) {}
  };
  template <class R, class History>
  RHEODEM_INLINE static R force(const ContactInputT<R>& c, History&, const Prepared& p) {
    const R approach = -dot(c.v_rel, c.n);
    return p.k1 * c.overlap + p.gamma(c.m_eff) * approach;
  }
  static double force(const ContactInput& c, ContactHistory& h, const ContactParams& p) {
    return force(c, h, Prepared(p));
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
  static constexpr bool lanes = false;
  static constexpr bool has_history = true;  // the maximal overlap (HistoryRest::max_overlap)
  struct Branch { double k2, delta0; };
  struct Prepared {
    NormalParams normal;
    Dashpot gamma;
    explicit Prepared(const ContactParams& p) : normal(p.normal), gamma(p.normal.gamma, p.damping) {}
  };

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

  static double force(const ContactInput& c, ContactHistory& h, const Prepared& p) {
    h.max_overlap = std::max(h.max_overlap, c.overlap);
    const double approach = -dot(c.v_rel, c.n);
    return spring_force(c.overlap, h.max_overlap, c.a_eff(), p.normal) + p.gamma(c.m_eff) * approach;
  }
  static double force(const ContactInput& c, ContactHistory& h, const ContactParams& p) {
    return force(c, h, Prepared(p));
  }

  // Energy recoverable by unloading from the current state (the elastic part).
  static double elastic_energy(const ContactInput& c, const ContactHistory& h, const ContactParams& p) {
    const Branch b = unloading_branch(h.max_overlap, c.a_eff(), p.normal);
    const double d = std::max(0.0, c.overlap - b.delta0);
    return 0.5 * b.k2 * d * d;
  }
};

}  // namespace rheodem
