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
  struct Nothing {};
  static constexpr bool has_tangential = !std::is_same_v<Tangential, NoTangential>;
  static constexpr bool has_rolling = !std::is_same_v<Rolling, NoRolling>;
  static constexpr bool has_torsion = !std::is_same_v<Torsion, NoTorsion>;
  // Whether a contact reads and writes HistoryRest (rolling and torsion springs, maximal overlap).
  static constexpr bool has_rest_history = has_rolling || has_torsion || Normal::has_history;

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

  // A contact between the two stages of its evaluation.
  template <class R>
  struct Started {
    VecOf<R> n;
    R fn{};  // signed normal force
    R arm_i{}, arm_j{};
    typename Tangential::template Trial<R> tangential;
    // rolling and torsion torque on i (those parts take one contact at a time)
    [[no_unique_address]] std::conditional_t<has_rolling || has_torsion, Vec3, Nothing> resist;
  };

  // One contact (R = double, History = ContactHistory) or two (R = Lanes, with the kernel's
  // per-lane copy of the history fields that lane-capable parts use), in two stages: start()
  // is everything up to the Coulomb test, finish() the rest. The force kernel runs start()
  // for a block of contacts before finishing them, so that the slip sqrt and division, at the
  // end of a long chain of dependent operations, overlap with other contacts' work instead of
  // holding up every contact in turn. evaluate() is both at once.
  template <class R, class History>
  RHEODEM_INLINE static Started<R> start(const ContactInputT<R>& c, History& h, const Prepared& p) {
    Started<R> s;
    s.n = c.n;
    s.fn = Normal::force(c, h, p.normal);
    s.arm_i = c.arm_i();
    s.arm_j = c.arm_j();
    if constexpr (has_tangential) s.tangential = Tangential::trial(c, tangential_velocity(c), s.fn, h, p.tangential);
    if constexpr (has_rolling || has_torsion) s.resist = resistance_torque(c, s.fn, h, p);
    return s;
  }
  template <class R, class History>
  RHEODEM_INLINE static PairForceT<R> finish(const Started<R>& s, History& h, const Prepared& p) {
    PairForceT<R> out;
    out.force = s.fn * s.n;
    if constexpr (has_tangential) {
      const VecOf<R> ft = Tangential::finish(s.tangential, h, p.tangential);
      out.force += ft;
      const VecOf<R> nxft = cross(s.n, ft);
      out.torque_i = -s.arm_i * nxft;
      out.torque_j = -s.arm_j * nxft;
    }
    // Parts that are off are not even called: adding their zero torques would still cost
    // six additions per pair (x + 0.0 cannot be folded away because of signed zeros).
    if constexpr (has_rolling || has_torsion) {
      out.torque_i += s.resist;
      out.torque_j -= s.resist;
    }
    return out;
  }
  template <class R, class History>
  RHEODEM_INLINE static PairForceT<R> evaluate(const ContactInputT<R>& c, History& h, const Prepared& p) {
    return finish(start(c, h, p), h, p);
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
