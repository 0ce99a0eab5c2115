#pragma once
// Walls of the split-bottom cell (and any cell with walls about the z axis).
//
// Rough walls are particles attached to the walls. Each particle has a motion kind, stored in
// Particles::species so that it travels with ghosts and migrants:
//   free      integrated (velocity Verlet)
//   fixed     never moves: zero inverse mass and inertia, so kicks leave v = w = 0 and drifts
//             leave x in place
//   rotating  moves rigidly with the outer cylinder: zero inverse mass and inertia, and
//             PrescribedRotation puts it on its circle after every drift, with v = Omega x r
//             and w = Omega (not integrated)
// Forces on wall particles are computed like any other (and could measure the wall torque) but
// move nothing.
//
// Smooth geometric walls (SmoothWalls) sit behind the rough layers and keep grains from leaking
// through its gaps: cylinders about z and a bottom plane split into a fixed inner disc and a
// rotating outer ring. A grain-wall contact goes through the same contact law as a pair, with
// the wall as a partner of infinite radius and mass whose surface velocity at the contact point
// is the wall's rigid velocity there, and with its own contact history.
#include <functional>
#include <vector>

#include "contact/contact_law.hpp"
#include "contact/contact_parameters.hpp"
#include "engine/simulation.hpp"

namespace rheodem {

enum class Motion : int { free = 0, fixed = 1, rotating = 2 };

inline Motion motion_of(const Particles& p, std::size_t i) { return static_cast<Motion>(p.species[i]); }
// Marks particle i as a wall particle of the given kind (zero inverse mass and inertia).
void attach_to_wall(Particles& p, std::size_t i, Motion kind);

// Rigid rotation about z at angular velocity omega (rad/s) of the `rotating` particles.
class PrescribedRotation : public BoundaryControl {
 public:
  explicit PrescribedRotation(double omega) : omega_(omega) {}
  double omega() const { return omega_; }
  void set_omega(double omega) { omega_ = omega; }
  // Called after the drift: the particle's position before the drift (x - dt v) is turned by
  // omega dt, so it stays on its circle whatever the drift did.
  void apply(Simulation& sim, double dt) override;

 private:
  double omega_;
};

struct CylinderWall {
  double radius = 0;
  bool grains_inside = true;  // outer cylinder: grains at r < radius; inner cylinder: r > radius
  double omega = 0;           // angular velocity about z
};

// The plane z = height, grains above; rotating at omega_outer for r > split_radius, at
// omega_inner inside.
struct SplitFloor {
  double height = 0;
  double split_radius = 0;
  double omega_inner = 0, omega_outer = 0;
};

class SmoothWalls : public ForceContribution {
 public:
  SmoothWalls(const ContactParams& contact, std::vector<CylinderWall> cylinders, std::vector<SplitFloor> floors);

  std::vector<CylinderWall>& cylinders() { return cylinders_; }
  std::vector<SplitFloor>& floors() { return floors_; }

  void add_forces(Simulation& sim) override;
  void stash_histories(Particles& p) override;
  void restore_histories(const Particles& p) override;

  // Force (and torque) of one wall contact: grain of radius r at x with velocity v and spin w,
  // overlap delta, unit normal n from the wall towards the grain, wall angular velocity omega.
  PairForce contact(double r, double m, const Vec3& x, const Vec3& v, const Vec3& w, double overlap,
                    const Vec3& n, double omega, double dt, ContactHistory& h) const;
  // Total contacts currently touching (this rank).
  long touching() const;

  // Torque about z exerted by this rank's grains on each wall surface in the last force
  // evaluation: minus the rate of change of the grains' angular momentum about z that the
  // contact gives them, -(x x F + tau)_z summed over its contacts.
  double cylinder_torque(std::size_t k) const { return torque_[k]; }
  double floor_torque(std::size_t k, bool outer) const { return torque_[cylinders_.size() + 2 * k + (outer ? 1 : 0)]; }

 private:
  std::size_t n_walls() const { return cylinders_.size() + floors_.size(); }
  std::vector<CylinderWall> cylinders_;
  std::vector<SplitFloor> floors_;
  std::function<PairForce(const ContactInput&, ContactHistory&)> law_;
  std::vector<ContactHistory> history_;  // n_walls per owned particle, by local index
  std::vector<double> torque_;           // per cylinder, then per floor (inner part, outer part)
};

}  // namespace rheodem
