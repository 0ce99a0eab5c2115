#pragma once
// Time-averaged, angle-averaged fields of the split-bottom cell on an (r, z) grid, from the
// coarse-graining module's cylindrical coordinates (analysis/cg/cg.hpp, coordinates "rz" about the
// cell's axis, over the wedge's opening): the scene's one CG mechanism. Vectors and tensors are
// in the local (r, phi, z) basis.
#include <memory>
#include <vector>

#include "analysis/cg/cg.hpp"
#include "engine/simulation.hpp"

namespace rheodem {

struct RZGrid {
  int nr = 0, nz = 0;
  double r0 = 0, r1 = 0, z0 = 0, z1 = 0;
  double dr() const { return (r1 - r0) / nr; }
  double dz() const { return (z1 - z0) / nz; }
  double r_centre(int i) const { return r0 + (i + 0.5) * dr(); }
  double z_centre(int k) const { return z0 + (k + 0.5) * dz(); }
  int index(int i, int k) const { return k * nr + i; }  // row major in z
  std::size_t size() const { return static_cast<std::size_t>(nr) * nz; }
};

// Fields per node (the CG nodes sit at the cell centres of the grid), averaged over angle and
// over the samples taken.
struct RZFields {
  RZGrid grid;
  long samples = 0;
  std::vector<double> count;            // grains per sample in the node's cell: n * opening * r dr dz
  std::vector<double> omega;            // v_phi / r of the CG velocity
  std::vector<double> omega_err;        // its standard error over the samples (uncorrelated estimate)
  std::vector<double> volume_fraction;
  std::vector<double> pressure;         // tr(sigma) / 3 of the CG stress (kinetic + contact), compressive positive
  std::vector<double> shear_stress;     // sqrt(s:s / 2), s the deviatoric stress
  std::vector<double> coordination;     // contacts per particle
  std::vector<double> strain_rate;      // sqrt(2 D':D') of the CG strain rate (cylindrical formulas)
  std::vector<double> inertial_number;  // strain_rate d / sqrt(p / rho_p)
  std::vector<double> p_star;           // p d / k
  std::vector<double> mu;               // shear_stress / pressure
};

// Anything that turns samples of a running simulation into RZFields.
class RZFieldSource {
 public:
  virtual ~RZFieldSource() = default;
  // Takes one sample; collective (all ranks call it at the same step). Needs the step's pair
  // forces (Simulation::recorded_contacts).
  virtual void sample(const Simulation& sim) = 0;
  // The averages so far, identical on every rank; collective.
  virtual RZFields fields(const Simulation& sim) const = 0;
};

// The CG (r, z) fields. Wall particles are deposited like grains (they have a mass and a
// prescribed velocity: 0 on the fixed walls, Omega x r on the rotating ones), so nodes within a
// kernel reach of the rough walls see the wall layer; the band lies away from the walls.
class CGRZFields : public RZFieldSource {
 public:
  // opening: the wedge angle; width: the Gaussian kernel's w; the material scales for I and p*.
  CGRZFields(RZGrid grid, double opening, double width, double mean_diameter, double particle_density,
             double stiffness);
  void sample(const Simulation& sim) override;
  RZFields fields(const Simulation& sim) const override;
  // Checkpoint/restart: the accumulator under "split_bottom.cg" (split_bottom_checkpoint.cpp).
  void save(CheckpointExtras& x) const;
  void load(const CheckpointExtras& x);

 private:
  RZGrid grid_;
  double opening_;
  cg::CoarseGraining cg_;
};

// An observer that samples a field source every `interval` steps from time `from` on, keeping
// the pair forces of the steps it samples (the CG contact stress needs them).
class FieldSampler : public Observer {
 public:
  FieldSampler(std::shared_ptr<RZFieldSource> source, long every, double from)
      : source_(std::move(source)), from_(from) { interval = every; }
  void observe(const Simulation& sim) override {
    if (sim.time() >= from_) source_->sample(sim);
  }
  bool wants_pair_forces() const override { return true; }

 private:
  std::shared_ptr<RZFieldSource> source_;
  double from_;
};

}  // namespace rheodem
