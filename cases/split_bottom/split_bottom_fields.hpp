#pragma once
// Time-averaged, angle-averaged fields of the split-bottom cell on an (r, z) grid, behind a
// small interface so the measurement does not depend on how the fields are made.
//
// TEMPORARY IMPLEMENTATION (BinnedRZFields): simple binning of particle centres (each grain
// counts wholly in the bin of its centre, each contact's virial in the bin of its owner).
// To be replaced by the coarse-graining module's cylindrical (r, z) fields at merge
// (analysis/, another branch): a class with the same RZFieldSource interface. Tensors are
// summed in the local (r, phi, z) basis of each grain.
#include <vector>

#include "core/simulation.hpp"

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

// Fields per cell, averaged over angle and over the samples taken (empty cells: count 0).
struct RZFields {
  RZGrid grid;
  long samples = 0;
  std::vector<double> count;         // grains per sample
  std::vector<double> omega;         // mean angular velocity v_phi / r of the grains
  std::vector<double> omega_err;     // its standard error over the samples (uncorrelated estimate)
  std::vector<double> volume_fraction;
  std::vector<double> pressure;      // contact stress, compressive positive: tr(sigma) / 3
  std::vector<double> shear_stress;  // sqrt(J2) of the deviatoric contact stress
  std::vector<double> coordination;  // contacts per grain
  std::vector<double> strain_rate;   // r |grad omega| (from the omega field, central differences)
};

// Anything that turns samples of a running simulation into RZFields.
class RZFieldSource {
 public:
  virtual ~RZFieldSource() = default;
  // Takes one sample; collective (all ranks call it at the same step).
  virtual void sample(const Simulation& sim) = 0;
  // The averages so far, identical on every rank; collective.
  virtual RZFields fields(const Simulation& sim) const = 0;
};

// TEMPORARY: binning of particle data (see the note at the top).
class BinnedRZFields : public RZFieldSource {
 public:
  // opening: the wedge angle (for the bin volumes).
  BinnedRZFields(RZGrid grid, double opening);
  void sample(const Simulation& sim) override;
  RZFields fields(const Simulation& sim) const override;

 private:
  RZGrid grid_;
  double opening_;
  long samples_ = 0;
  // running sums over samples (this rank's grains)
  std::vector<double> n_, omega_, omega1_sample_, omega2_sample_, occupied_, solid_, pressure_, shear_, contacts_;
};

// An observer that samples a field source every `interval` steps from time `from` on.
class FieldSampler : public Observer {
 public:
  FieldSampler(std::shared_ptr<RZFieldSource> source, long every, double from)
      : source_(std::move(source)), from_(from) { interval = every; }
  void observe(const Simulation& sim) override {
    if (sim.time() >= from_) source_->sample(sim);
  }

 private:
  std::shared_ptr<RZFieldSource> source_;
  double from_;
};

}  // namespace rheodem
