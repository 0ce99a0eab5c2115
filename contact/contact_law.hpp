#pragma once
// A contact law is a composition of four parts chosen once per scene, so the force kernel is
// compiled for exactly the physics the scene asks for (a part that is off costs nothing).
#include <type_traits>

#include "contact/contact_geometry.hpp"
#include "contact/normal_force.hpp"
#include "contact/rolling_torsion.hpp"
#include "contact/tangential_force.hpp"

namespace rheodem {

template <class Normal, class Tangential, class Rolling, class Torsion>
struct ContactLaw {
  static constexpr bool has_tangential = !std::is_same_v<Tangential, NoTangential>;
  static constexpr bool has_rolling = !std::is_same_v<Rolling, NoRolling>;
  static constexpr bool has_torsion = !std::is_same_v<Torsion, NoTorsion>;

  // The parts' parameters in the form the pair loop uses (hoisted constants, decoded damping
  // mode); the force kernel builds this once per evaluation.
  struct Prepared {
    typename Normal::Prepared normal;
    typename Tangential::Prepared tangential;
    typename Rolling::Prepared rolling;
    typename Torsion::Prepared torsion;
    explicit Prepared(const ContactParams& p) : normal(p), tangential(p), rolling(p), torsion(p) {}
  };

  // Whether the kernel may evaluate two contacts at once (all parts written for any real type;
  // see contact_geometry.hpp). Laws with a scalar-only part take one contact at a time.
  static constexpr bool lanes = RHEODEM_LANES && Normal::lanes && Tangential::lanes &&
                                Rolling::lanes && Torsion::lanes;

  // Relative tangential velocity at the contact point (surfaces of i and j). The rotational
  // part n x (...) is tangential already, so only v_rel's normal component is removed; that
  // dot product is the normal approach speed the normal part computes too (shared after
  // inlining), which keeps one dot product off the critical path.
  template <class R>
  RHEODEM_INLINE static VecOf<R> tangential_velocity(const ContactInputT<R>& c) {
    return c.v_rel + cross(c.n, c.arm_i() * c.w_i + c.arm_j() * c.w_j) - dot(c.v_rel, c.n) * c.n;
  }

  // One contact (R = double, History = ContactHistory) or two (R = Lanes, with the kernel's
  // per-lane copy of the history fields that lane-capable parts use).
  template <class R, class History>
  RHEODEM_INLINE static PairForceT<R> evaluate(const ContactInputT<R>& c, History& h, const Prepared& p) {
    const R fn = Normal::force(c, h, p.normal);
    PairForceT<R> out;
    out.force = fn * c.n;
    if constexpr (has_tangential) {
      const VecOf<R> ft = Tangential::force(c, tangential_velocity(c), fn, h, p.tangential);
      out.force += ft;
      const VecOf<R> nxft = cross(c.n, ft);
      out.torque_i = -c.arm_i() * nxft;
      out.torque_j = -c.arm_j() * nxft;
    }
    // Parts that are off are not even called: adding their zero torques would still cost
    // six additions per pair (x + 0.0 cannot be folded away because of signed zeros).
    if constexpr (has_rolling || has_torsion) {
      const Vec3 resist = resistance_torque(c, fn, h, p);
      out.torque_i += resist;
      out.torque_j -= resist;
    }
    return out;
  }
  static Vec3 resistance_torque(const ContactInput& c, double fn, ContactHistory& h, const Prepared& p) {
    if constexpr (has_rolling && has_torsion)
      return Rolling::torque(c, fn, h, p.rolling) + Torsion::torque(c, fn, h, p.torsion);
    else if constexpr (has_rolling)
      return Rolling::torque(c, fn, h, p.rolling);
    else
      return Torsion::torque(c, fn, h, p.torsion);
  }
  static PairForce evaluate(const ContactInput& c, ContactHistory& h, const ContactParams& p) {
    return evaluate(c, h, Prepared(p));
  }

  static double elastic_energy(const ContactInput& c, const ContactHistory& h, const ContactParams& p) {
    return Normal::elastic_energy(c, h, p) + Tangential::elastic_energy(h, p) +
           Rolling::elastic_energy(h, p) + Torsion::elastic_energy(h, p);
  }
};

// Calls visit(ContactLaw<...>{}) with the law that the parameters ask for.
template <class Visitor>
decltype(auto) select_contact_law(const ContactParams& p, Visitor&& visit) {
  auto with_torsion = [&](auto normal, auto tangential, auto rolling) -> decltype(auto) {
    using N = decltype(normal);
    using T = decltype(tangential);
    using R = decltype(rolling);
    if (p.torsion.active()) return visit(ContactLaw<N, T, R, TorsionSpring>{});
    return visit(ContactLaw<N, T, R, NoTorsion>{});
  };
  auto with_rolling = [&](auto normal, auto tangential) -> decltype(auto) {
    if (p.rolling.active()) return with_torsion(normal, tangential, RollingSpring{});
    return with_torsion(normal, tangential, NoRolling{});
  };
  auto with_tangential = [&](auto normal) -> decltype(auto) {
    if (p.tangential.active()) return with_rolling(normal, CoulombSpringTangential{});
    return with_rolling(normal, NoTangential{});
  };
  if (p.normal.hysteretic()) return with_tangential(HystereticNormal{});
  return with_tangential(LinearNormal{});
}

}  // namespace rheodem
