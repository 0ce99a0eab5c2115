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
    const std::size_t n_owned = p.n_owned;
    if (sums.wanted) sums.resize(n_owned);
    const bool direct = omp_threads() == 1;
    if (!direct) buffer.force.resize(nl.n_pairs());

#pragma omp parallel for schedule(dynamic, 64) if (!direct)
    for (std::size_t i = 0; i < n_owned; ++i) {
      const Vec3 xi = p.x[i];
      const double ri = p.radius[i];
      for (std::uint32_t k = nl.first(i); k < nl.first(i + 1); ++k) {
        const std::uint32_t j = nl.partner(k);
        const Vec3 rij = xi - p.x[j];
        const double d2 = norm2(rij);
        const double rsum = ri + p.radius[j];
        if (d2 >= rsum * rsum) {
          if (nl.touching(k)) {  // contact broken: its history is forgotten
            nl.history(k) = ContactHistory{};
            nl.touching(k) = 0;
          }
          if (!direct) buffer.force[k] = PairForce{};
          continue;
        }
        ContactHistory& h = nl.history(k);
        nl.touching(k) = 1;
        const double dist = std::sqrt(d2);
        ContactInput c;
        c.n = (1.0 / dist) * rij;
        c.overlap = rsum - dist;
        c.v_rel = p.v[i] - p.v[j];
        c.w_i = p.w[i];
        c.w_j = p.w[j];
        c.r_i = ri;
        c.r_j = p.radius[j];
        c.m_eff = p.mass[i] * p.mass[j] / (p.mass[i] + p.mass[j]);
        c.dt = dt;
        const PairForce pf = Law::evaluate(c, h, cp);
        if (direct) {
          p.f[i] += pf.force;
          p.f[j] -= pf.force;
          p.t[i] += pf.torque_i;
          p.t[j] += pf.torque_j;
        } else {
          buffer.force[k] = pf;
        }
        if (sums.wanted) {
          add_outer(sums.virial[i], rij, pf.force);
          ++sums.contacts[i];
          if (j >= n_owned) ++sums.ghost_contacts[i];
        }
      }
    }
    if (!direct) gather(p, nl, buffer);
  }

 private:
  static void gather(Particles& p, const NeighborList& nl, const PairForceBuffer& buffer) {
    const std::size_t n = p.size();
#pragma omp parallel for schedule(static)
    for (std::size_t a = 0; a < n; ++a) {
      Vec3 f = p.f[a], t = p.t[a];
      for (std::uint32_t q = nl.incidence_first(a); q < nl.incidence_first(a + 1); ++q) {
        const std::uint32_t code = nl.incidence(q);
        const PairForce& pf = buffer.force[code >> 1];
        if (code & 1u) {
          f -= pf.force;
          t += pf.torque_j;
        } else {
          f += pf.force;
          t += pf.torque_i;
        }
      }
      p.f[a] = f;
      p.t[a] = t;
    }
  }
};

}  // namespace rheodem
