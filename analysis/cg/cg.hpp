#pragma once
// Coarse graining (CG): continuum fields from particles and contacts, in the spirit of
// MercuryDPM's CG, with the kernel, the coordinates and the fields as independent choices.
//
// A particle i contributes m_i psi(r - x_i) to the density at r; a contact c between i and j
// contributes f_ij (x) r_ij times the line integral of psi along the branch from x_i to x_j to the
// contact stress (Goldhirsch 2010; Weinhart et al. 2012). Here, as in the engine's virial
// (Simulation::measure_stress), stress is compressive positive: sigma_c = sum r_ij (x) f_ij psi,
// r_ij = x_i - x_j, f_ij the force on i; component [a][b] = r_a f_b.
//
// Kernels (all normalised to unit integral over the resolved dimensions):
//   gaussian  exp(-r^2 / 2w^2), cut at c = 3w and renormalised over the ball of radius c
//   lucy      (1 + 3q)(1 - q)^3, q = r/c, with c = w (compact, C^2 at the cut-off)
// Coordinates:
//   0d        the whole domain: psi = 1/V (the fields are the box averages)
//   x, y, z   1-D profile; the kernel is 1-D in that coordinate, divided by the cross-section
//   xy, xz, yz, xyz   2-D / 3-D Cartesian grids (the kernel in the resolved coordinates)
//   rz        cylinder about the z axis through (axis_x, axis_y), averaged over the angle: a 2-D
//             kernel in (r, z) divided by (angle * r), so that integrating over angle * r dr dz
//             returns the mass exactly. Vectors and tensors are in the local (r, phi, z) basis.
// Nodes sit at cell centres: lo + (i + 1/2) h. Along a periodic axis the nodes span the box and
// follow it when it breathes (stored as fractions of L); along open axes and for rz the range is
// given.
//
// Fields (each snapshot; time-averaged with standard errors across samples):
//   number_density, density, volume_fraction, momentum, velocity = momentum / density,
//   kinetic_stress = sum m v(x)v psi - density V(x)V (fluctuations about the CG velocity V at the
//   node), contact_stress, stress = kinetic + contact, coordination = sum_i z_i psi / number
//   density, fabric = sum_i sum_c n(x)n psi / number density (trace = coordination).
// Derived from the time-averaged fields: strain_rate D = (grad V + grad V^T)/2 (central
// differences; one-sided at open ends; across a Lees-Edwards y face of a 1-D y profile with the
// velocity jump; in rz the cylindrical formulas), pressure p = tr sigma / 3, shear_stress
// tau = sqrt(s:s / 2) with s the deviatoric stress, mu = tau / p, shear_rate
// gamma_dot = sqrt(2 D':D') (= dV_x/dy in simple shear), inertial_number
// I = gamma_dot d / sqrt(p / rho_p), p_star = p d / k.
// Standard errors are given for the per-snapshot fields (treating snapshots as independent:
// choose the interval longer than the velocity correlation time), not for derived fields.
//
// Contact line integrals: Cartesian Gaussian exactly (erf over the part of the branch inside the
// cut-off ball), Cartesian Lucy with Gauss-Legendre on that part (error < 1e-10 relative at the
// default 8 points, see tests/test_cg.cpp), rz with Gauss-Legendre over the whole branch (the
// (r, z) path is not a straight line), tensor in the basis at the contact's midpoint.
//
// Periodic and Lees-Edwards images: a particle near a face contributes to nodes across it. Along
// x and z the node index wraps (pure translations); along y each image is built by the cell
// (PeriodicCell::image_position / image_velocity), so a Lees-Edwards image carries its x shift
// and velocity jump. Images come from the cell, not the halo: the kernel reaches 3w, further than
// the halo's 2 r_max + skin. A contact's partner j may be a ghost: its image position is used,
// so the branch is the physical one. rz coordinates use no images (a wedge's rotated images
// have the same (r, z); keep the nodes' reach away from other periodic faces).
//
// Parallel: each rank deposits its owned particles and the contacts its pair list holds (each
// contact is held once over all ranks, at its lower-id particle), onto the whole grid; one
// MPI_Allreduce sums the grid. Only the summation order depends on the rank count (fields agree
// to round-off, tested to 1e-12 relative). Output: each rank writes its block of nodes
// (collective parallel HDF5).
//
// API (any scene with a Simulation):
//   cg::Definition def = ...;                      // or cg::read_definitions(config, material)
//   cg::CoarseGraining g(def);
//   cg::Raw raw = g.evaluate(sim);                 // one snapshot: needs the pair forces of the
//                                                  // step (Simulation::recorded_contacts)
//   g.accumulate(raw, sim);                        // into g.state() (time average)
//   cg::Fields f = g.result(sim.cell());           // means, standard errors, derived fields
//   g.write(run_file, sim.cell());                 // /cg/<name>/NNNN + XDMF
// or live: sim.add_observer(std::make_shared<cg::Observer>(def, run_file, sim.step_count()));
#include <array>
#include <cstdint>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

#include "core/periodic_cell.hpp"
#include "engine/simulation.hpp"
#include "core/vec3.hpp"

namespace rheodem {
class RunFile;
class Config;
struct CheckpointExtras;
struct KeyTable;
}

namespace rheodem::cg {

enum class KernelShape { gaussian, lucy };
enum class Coordinates { zero_d, x, y, z, xy, xz, yz, xyz, rz };

const char* name_of(KernelShape k);
const char* name_of(Coordinates c);

// psi of width w in `dims` (1, 2 or 3) dimensions, unit integral over R^dims.
class Kernel {
 public:
  Kernel(KernelShape shape, double width, int dims, int quadrature_points = 8);
  double cutoff() const { return cutoff_; }
  double value(double r2) const;  // psi at squared distance r2 (0 beyond the cut-off)
  // The integral over s in [0, 1] of psi(sqrt(A s^2 + 2 B s + C)): the weight of a branch at a
  // node, with A = |r_ij|^2, B = a . r_ij, C = |a|^2, a = node - x_i (resolved components).
  double line_integral(double A, double B, double C) const;

 private:
  KernelShape shape_;
  double width_, cutoff_, norm_;
  std::vector<double> gl_x_, gl_w_;  // Gauss-Legendre points and weights on [0, 1]
};

// Gauss-Legendre points and weights on [0, 1].
void gauss_legendre(int n, std::vector<double>& x, std::vector<double>& w);

struct Definition {
  std::string name = "cg";
  Coordinates coordinates = Coordinates::zero_d;
  KernelShape kernel = KernelShape::gaussian;
  double width = 1;                   // w (unused for 0d)
  std::array<int, 3> nodes{1, 1, 1};  // Cartesian: per x, y, z (resolved axes only); rz: [0] r, [2] z
  // Node ranges along open Cartesian axes and for rz ([0] r, [2] z). Periodic axes span the box.
  std::array<double, 3> lo{0, 0, 0}, hi{0, 0, 0};
  double axis_x = 0, axis_y = 0;      // rz: the cylinder axis (parallel to z)
  double angle = 2 * std::numbers::pi;  // rz: angular extent of the domain (a wedge: its opening)
  int quadrature_points = 8;
  // Steps between evaluations (live). The default keeps live CG under 10% of the run time for
  // every coordinate system measured in bench/cg_cost.cpp (see docs/cg.md); 1000 steps are
  // 20 contact times at dt = t_c/50, so successive samples are nearly independent.
  long interval = 1000;
  long start_step = 0;   // live: first evaluation this many steps after the observer is added
  long window = 0;       // evaluations per written average; 0: one average over the whole run
  // Scales of the derived I and p*.
  double mean_diameter = 1, particle_density = 1, stiffness = 1;
};

// Raw sums per node of one evaluation (linear in particles and contacts; summed over ranks).
enum RawSlot : int { kN = 0, kRho = 1, kPhi = 2, kMom = 3, kMvv = 6, kContact = 15, kZ = 24, kFabric = 25, kRaw = 34 };
struct Raw {
  std::vector<double> v;  // nodes x kRaw
  Vec3 box;               // box lengths at the evaluation
  long step = 0;
  double time = 0;
};

// One output field: `components` values per node (1 scalar, 3 vector, 9 tensor row-major).
struct FieldSpec {
  const char* name;
  int components;
  const char* units;  // in the scene's units: M mass, L length, T time
};
// The per-snapshot fields, in order; each has a mean and a standard error.
const std::vector<FieldSpec>& snapshot_fields();
// The derived fields, computed from the means.
const std::vector<FieldSpec>& derived_fields();

// Accumulated time average over the evaluations of one window. Everything a checkpoint needs to
// resume a window (with the Definition); analysis/cg/cg_checkpoint.cpp stores these members as they
// are (no pointers, no derived data).
struct State {
  long samples = 0;
  long first_step = -1, last_step = -1;
  double first_time = 0, last_time = 0;
  Vec3 box_sum;                 // sum of box lengths (grid coordinates at the mean box)
  std::vector<double> mean, m2;  // Welford: per node and snapshot-field component
  long windows_written = 0;
};

struct Fields {
  std::vector<std::string> names;            // snapshot fields, then derived
  std::vector<int> components;
  std::vector<std::vector<double>> mean;     // per field: nodes x components
  std::vector<std::vector<double>> error;    // per snapshot field (empty for derived)
  std::vector<std::vector<double>> coords;   // per resolved coordinate: node positions
  std::vector<std::string> coord_names;      // e.g. {"y"} or {"x","y","z"} or {"r","z"}
  std::vector<std::size_t> shape;            // node counts, slowest first (z, y, x) / (z, r)
  std::size_t nodes = 0;
  long samples = 0;
};

class CoarseGraining {
 public:
  explicit CoarseGraining(Definition def);
  const Definition& definition() const { return def_; }
  std::size_t nodes() const { return nodes_; }
  int resolved_dims() const { return dims_; }

  // One snapshot: deposits this rank's particles and contacts and sums over ranks (collective).
  Raw evaluate(const Simulation& sim) const;
  // Per-snapshot fields of a raw evaluation (nodes x sum of snapshot-field components).
  std::vector<double> snapshot_values(const Raw& raw) const;
  void accumulate(const Raw& raw);
  void reset() { state_ = State{}; state_.windows_written = written_; }
  const State& state() const { return state_; }
  State& state() { return state_; }
  // Checkpoint/restart: the accumulator and the number of windows written (the next group's
  // index) as they were when `s` was taken.
  void restore(const State& s) { state_ = s; written_ = s.windows_written; }
  std::size_t accumulator_size() const;  // length of State::mean and m2 once a sample is in

  // Means, standard errors and derived fields of the current window.
  Fields result(const PeriodicCell& cell) const;
  // Writes the current window as /cg/<name>/NNNN (collective), and the XDMF beside the file.
  void write(RunFile& file, const PeriodicCell& cell);

  double cell_volume(const Vec3& box) const;  // volume a node stands for (sum over nodes = domain)

 private:
  struct Axis {
    int cart = -1;       // Cartesian axis (0, 1, 2) or -1 for r
    int n = 1;
    bool periodic_box = false;  // spans the box [0, L): nodes at fractions of L
    double lo = 0, hi = 1;      // fixed ranges
  };
  double axis_lo(int a, const Vec3& box) const;
  double axis_h(int a, const Vec3& box) const;
  template <class F> void deposit_point(const Simulation& sim, const Vec3& x, F&& f) const;
  template <class F> void deposit_segment(const Simulation& sim, const Vec3& xi, const Vec3& rij, F&& f) const;
  void add_contacts(const Simulation& sim, std::vector<double>& contacts, std::vector<double>& fabric,
                    std::vector<double>& raw) const;
  void add_particles(const Simulation& sim, const std::vector<double>& contacts, const std::vector<double>& fabric,
                     std::vector<double>& raw) const;
  std::vector<double> strain_rate(const std::vector<double>& velocity, const PeriodicCell& cell, const Vec3& box) const;
  void write_xdmf(const RunFile& file, const Fields& f) const;

  Definition def_;
  Kernel kernel_;
  int dims_ = 0;
  std::array<Axis, 3> axes_{};
  std::array<std::size_t, 3> stride_{1, 1, 1};
  std::size_t nodes_ = 1;
  State state_;
  long written_ = 0;
};

// Checkpoints (analysis/cg/cg_checkpoint.cpp): the accumulator of `g` (State, with the number of
// windows written) under KEY.meta, KEY.mean, KEY.m2; load throws CheckpointError if it does not
// fit g's grid.
void save_accumulator(const CoarseGraining& g, const std::string& key, CheckpointExtras& x);
void load_accumulator(CoarseGraining& g, const std::string& key, const CheckpointExtras& x);

// Live CG: evaluates every `interval` steps from `start_step` on, writes each completed window
// (or, with window = 0, one average at the end of the run). Reports its own cost.
class Observer : public rheodem::Observer {
 public:
  Observer(Definition def, std::shared_ptr<RunFile> file, long phase_start_step);
  void observe(const Simulation& sim) override;
  void finish(const Simulation& sim) override;
  bool wants_pair_forces() const override { return true; }
  const CoarseGraining& cg() const { return cg_; }
  double seconds() const { return seconds_; }
  long evaluations() const { return evaluations_; }

  // Checkpoint/restart (analysis/cg/cg_checkpoint.cpp), under keys "cg.<name>.*": the running
  // accumulator, the counters, and (with keep_written_windows) every window written so far with
  // the cell it was written with, so that a restarted run, which writes a new output file,
  // rewrites them bitwise as they were (the time series is replayed the same way).
  void keep_written_windows() { keep_windows_ = true; }
  void save(CheckpointExtras& x) const;
  // Restores the accumulator and counters and writes the stored windows to this observer's file.
  void load(const CheckpointExtras& x);

 private:
  void write_window(const Simulation& sim);
  struct WrittenWindow {
    State state;
    PeriodicCell::State cell;
  };
  CoarseGraining cg_;
  std::shared_ptr<RunFile> file_;
  long phase_start_;
  double seconds_ = 0;
  long evaluations_ = 0;
  bool keep_windows_ = false;
  std::vector<WrittenWindow> written_;
};

// Reads [cg.<name>] tables: coordinates, kernel, width, nx/ny/nz (Cartesian) or nr/nz (rz),
// x_min/x_max... for open axes, r_min, r_max, z_min, z_max, axis_x, axis_y, angle_degrees (rz),
// interval, start_step, window, quadrature_points. The material scales come from the scene.
// A scene with a progress unit (simple shear: unit "strain", steps_per_unit = 1 / (gamma_dot dt))
// also accepts interval_<unit> and start_<unit> instead of interval and start_step.
std::vector<Definition> read_definitions(Config& cfg, double mean_diameter, double particle_density,
                                         double stiffness, const std::string& unit = "",
                                         double steps_per_unit = 0);
// The [cg.NAME] keys with their defaults and ranges (core/config_keys.hpp; `rheodem keys`).
// The table lists interval_strain and start_strain, the unit the simple-shear scene passes.
const KeyTable& cg_keys();

}  // namespace rheodem::cg
