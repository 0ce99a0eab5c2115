#pragma once
// Particle storage: structure of arrays of Vec3, so the force kernel streams only the
// fields it needs (x, v, w, r, m) and the integrator vectorises over contiguous arrays; force and
// torque side by side (ForceTorque).
// Owned particles occupy [0, n_owned); halo images (ghosts) follow in [n_owned, size()).
#include <cstddef>
#include <cstdint>
#include <vector>

#include "core/contact_history.hpp"
#include "core/vec3.hpp"

namespace rheodem {

// A particle's force and torque on one 64-byte line. The pair kernel adds to both of a partner at
// once, and scattered partners are its misses: as two arrays of 24-byte Vec3s, which straddle
// lines, that took two to four lines per partner. SS on one core: 0.980 / 0.971 / 0.953 of the
// time per particle-step at 4096 / 32768 / 262144 particles (docs/contributing.md).
struct alignas(64) ForceTorque {
  Vec3 f, t;  // force, torque
};

struct Particles {
  std::vector<std::int64_t> id;  // global id, unique across ranks and images
  std::vector<int> species;      // 0: free grain
  std::vector<double> radius, mass, inv_mass, inv_inertia;
  std::vector<Vec3> x, v, w;     // position, velocity, angular velocity
  std::vector<ForceTorque> ft;   // force and torque
  std::size_t n_owned = 0;

  // The velocity predictor's half-step velocities v(t + dt/2) and w(t + dt/2), while v and w hold
  // the predicted ones that the dashpots see (from the kick and drift to the final half kick).
  // With `half_step` on they have an entry per particle like every other field (the ghosts'
  // entries are unused) and travel with v and w: wrapping maps them by the same image, sorting
  // and migration carry them. Off (empty) without the predictor.
  std::vector<Vec3> v_half, w_half;
  bool half_step = false;
  void keep_half_step(bool on);
  // Sets both the velocity and, with half_step, the half-step velocity (a prescribed motion).
  void set_velocity(std::size_t i, const Vec3& vel, const Vec3& omega) {
    v[i] = vel;
    w[i] = omega;
    if (half_step) {
      v_half[i] = vel;
      w_half[i] = omega;
    }
  }

  // Contact histories carried by each owned particle between pair-list rebuilds (CSR by local
  // index, partner global id > own id); filled by the neighbour list before wrapping,
  // migration or sorting, and emptied again into the new pair list.
  std::vector<std::uint32_t> history_first;
  std::vector<StoredHistory> history_store;

  std::size_t size() const { return x.size(); }
  std::size_t n_ghost() const { return size() - n_owned; }

  // Appends one owned particle (before any ghosts exist).
  void add(std::int64_t gid, double r, double density, const Vec3& pos, const Vec3& vel = {},
           const Vec3& omega = {}, int sp = 0);
  // Copies the state of particle `src` to a new slot at the end (a ghost).
  std::size_t push_copy(std::size_t src);
  void drop_ghosts();
  // Keeps the ghosts g (0-based among the ghosts) with keep[g], in their order; returns each old
  // ghost's new local index (n_owned + its rank among the kept), or kDropped.
  static constexpr std::uint32_t kDropped = 0xffffffffu;
  std::vector<std::uint32_t> keep_ghosts(const std::vector<std::uint8_t>& keep);
  void resize(std::size_t n);
  // Reorders or selects the owned particles (no ghosts present): new slot k takes old slot
  // order[k]; slots not named are dropped. Stashed contact histories move with their particles.
  void permute(const std::vector<std::uint32_t>& order);

 private:
  // The storage permute() gathers into, one per element type, swapped with each array in turn
  // (particles.cpp): kept so that rebuilds reuse memory instead of mapping fresh pages.
  struct Spares {
    std::vector<std::int64_t> ids;
    std::vector<int> ints;
    std::vector<double> reals;
    std::vector<Vec3> vectors;
    std::vector<ForceTorque> forces;
    std::vector<std::uint32_t> first;
    std::vector<StoredHistory> history;
  } spares_;
};

double sphere_mass(double radius, double density);

// The forces and the torques as arrays of their own (checkpoint files, tests), and back.
std::vector<Vec3> forces(const Particles& p);
std::vector<Vec3> torques(const Particles& p);
void set_forces_and_torques(Particles& p, const std::vector<Vec3>& f, const std::vector<Vec3>& t);

// Makes room for n elements with an eighth to spare when the storage is too small: arrays that
// are refilled at every rebuild with a slowly varying count then grow once, not by doubling
// (the 60 MB history store at 262144 particles) and not again at the next few rebuilds.
template <class T>
void reserve_with_headroom(std::vector<T>& a, std::size_t n) {
  if (n > a.capacity()) a.reserve(n + n / 8);
}

}  // namespace rheodem
