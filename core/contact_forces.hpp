#pragma once
// The pair force kernel, compiled once per contact law (see contact/contact_law.hpp).
//
// Determinism: with one thread, forces are accumulated directly in pair order. With several
// threads, each pair force is stored, then every particle gathers its pair forces in the same
// increasing pair order. Both paths add the same numbers in the same order, so the result is
// bitwise identical for any OMP_NUM_THREADS.
#include <vector>

#include "contact/contact_law.hpp"
#include "contact/contact_parameters.hpp"
#include "core/neighbor_list.hpp"
#include "core/particles.hpp"

#ifdef _OPENMP
#include <omp.h>
#endif

namespace rheodem {

// Per-owned-particle sums made by the kernel on request (pairs counted at their owner i).
struct ContactSums {
  std::vector<Mat3> virial;       // sum over i's pairs of r_ij (x) f_ij, r_ij = x_i - x_j
  std::vector<int> contacts;      // number of i's pairs in contact
  std::vector<int> ghost_contacts;  // contacts whose partner is a ghost
  bool wanted = false;
  void resize(std::size_t n) { virial.assign(n, Mat3{}); contacts.assign(n, 0); ghost_contacts.assign(n, 0); }
};

struct PairForceBuffer {
  std::vector<PairForce> force;
};

inline int omp_threads() {
#ifdef _OPENMP
  return omp_get_max_threads();
#else
  return 1;
#endif
}

template <class Law>
class ContactForceKernel {
 public:
  void operator()(Particles& p, NeighborList& nl, const ContactParams& cp, double dt,
                  ContactSums& sums, PairForceBuffer& buffer) const {
    if (sums.wanted) sums.resize(p.n_owned);
    const bool direct = omp_threads() == 1;
    if (!direct) buffer.force.resize(nl.n_pairs());
    // Both flags are fixed for a whole evaluation: each combination gets its own pair loop,
    // with no per-pair tests of them.
    const typename Law::Prepared law(cp);
    if (direct) {
      if (sums.wanted) pair_loop<true, true>(p, nl, law, dt, sums, nullptr);
      else pair_loop<true, false>(p, nl, law, dt, sums, nullptr);
    } else {
      if (sums.wanted) pair_loop<false, true>(p, nl, law, dt, sums, buffer.force.data());
      else pair_loop<false, false>(p, nl, law, dt, sums, buffer.force.data());
      gather(p, nl, buffer);
    }
  }

 private:
  // direct: one thread, forces accumulated in pair order; otherwise pair forces are stored for
  // gather(). want_sums: per-particle virial and contact counts.
  template <bool direct, bool want_sums>
  static void pair_loop(Particles& p, NeighborList& nl, const typename Law::Prepared& law_params,
                        double dt, ContactSums& sums, PairForce* __restrict stored) {
    const std::size_t n_owned = p.n_owned;
    // A local copy: the compiler can keep the constants in registers, where a reference
    // would have to be re-read after every store that might alias it.
    const typename Law::Prepared law = law_params;
    // Raw pointers: the byte-sized touching flags may alias anything, and would otherwise make
    // the compiler reload every vector's data pointer after each store.
    const Vec3* __restrict x = p.x.data();
    const Vec3* __restrict v = p.v.data();
    const Vec3* __restrict w = p.w.data();
    const double* __restrict radius = p.radius.data();
    const double* __restrict mass = p.mass.data();
    Vec3* __restrict f = p.f.data();
    Vec3* __restrict t = p.t.data();
    const std::uint32_t* __restrict first = nl.first_data();
    const std::uint32_t* __restrict partner = nl.partner_data();
    ContactHistory* __restrict history = nl.history_data();
    std::uint8_t* __restrict touching = nl.touching_data();

#pragma omp parallel for schedule(dynamic, 64) if (!direct)
    for (std::size_t i = 0; i < n_owned; ++i) {
      const Vec3 xi = x[i];
      const double ri = radius[i], mi = mass[i];
      Vec3 fi{}, ti{};
      for (std::uint32_t k = first[i]; k < first[i + 1]; ++k) {
        const std::uint32_t j = partner[k];
        const Vec3 rij = xi - x[j];
        const double d2 = norm2(rij);
        const double rsum = ri + radius[j];
        if (d2 >= rsum * rsum) {
          if (touching[k]) {  // contact broken: its history is forgotten
            history[k] = ContactHistory{};
            touching[k] = 0;
          }
          if constexpr (!direct) stored[k] = PairForce{};
          continue;
        }
        touching[k] = 1;
        // 1/|r| as |r| (1/|r|^2): the sqrt and the division run in parallel, not in series.
        const double dist = std::sqrt(d2);
        const double inv_d2 = 1.0 / d2;
        ContactInput c;
        c.n = (dist * inv_d2) * rij;
        c.overlap = rsum - dist;
        c.v_rel = v[i] - v[j];
        c.w_i = w[i];
        c.w_j = w[j];
        c.r_i = ri;
        c.r_j = radius[j];
        c.m_eff = mi * mass[j] / (mi + mass[j]);
        c.dt = dt;
        const PairForce pf = Law::evaluate(c, history[k], law);
        if constexpr (direct) {
          // i's own pairs are summed in registers and added as one block; gather() adds the
          // same block at the same place in pair order, so both paths stay bitwise equal.
          fi += pf.force;
          ti += pf.torque_i;
          f[j] -= pf.force;
          t[j] += pf.torque_j;
        } else {
          stored[k] = pf;
        }
        if constexpr (want_sums) {
          add_outer(sums.virial[i], rij, pf.force);
          ++sums.contacts[i];
          if (j >= n_owned) ++sums.ghost_contacts[i];
        }
      }
      if (direct && first[i] != first[i + 1]) {
        f[i] += fi;
        t[i] += ti;
      }
    }
  }

  // Adds, for each particle, its pair forces in increasing pair order. The pairs a owns
  // are consecutive in that order; they are summed into one block first, as the direct path
  // does, so both paths add the same numbers in the same way.
  static void gather(Particles& p, const NeighborList& nl, const PairForceBuffer& buffer) {
    const std::size_t n = p.size();
#pragma omp parallel for schedule(static)
    for (std::size_t a = 0; a < n; ++a) {
      Vec3 f = p.f[a], t = p.t[a];
      const std::uint32_t end = nl.incidence_first(a + 1);
      for (std::uint32_t q = nl.incidence_first(a); q < end;) {
        const std::uint32_t code = nl.incidence(q);
        if (code & 1u) {
          const PairForce& pf = buffer.force[code >> 1];
          f -= pf.force;
          t += pf.torque_j;
          ++q;
          continue;
        }
        Vec3 fi{}, ti{};
        for (; q < end && !(nl.incidence(q) & 1u); ++q) {
          const PairForce& pf = buffer.force[nl.incidence(q) >> 1];
          fi += pf.force;
          ti += pf.torque_i;
        }
        f += fi;
        t += ti;
      }
      p.f[a] = f;
      p.t[a] = t;
    }
  }
};

}  // namespace rheodem
