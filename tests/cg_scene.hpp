#pragma once
// Scenes and helpers shared by the coarse-graining tests (serial and 2-rank).
#include <cmath>
#include <functional>
#include <memory>
#include <numbers>
#include <random>
#include <vector>

#include "analysis/cg/cg.hpp"
#include "cases/packing.hpp"
#include "contact/parameter_helpers.hpp"
#include "engine/simulation.hpp"
#include "tests/contact_setups.hpp"

namespace rheodem::cg_test {

inline ContactParams frictional() { return test::linear_contact(1e5, 0.8, test::pair_mass(0.5, 1.0), 0.3); }

inline double contact_time() { return test::undamped_contact_time(1e5, test::pair_mass(0.5, 1.0)); }

// Dense (phi ~ 0.62), agitated, overlapping polydisperse packing of n spheres, the same on
// every rank; velocities: `rate` (y - L_y/2) along x plus Gaussian noise of size `noise`.
inline Packing dense_scene(std::uint64_t seed, int n = 600, double rate = 0, double noise = 0.3) {
  Packing gas = random_packing(n, 2.0 / 3.0, 4.0 / 3.0, 1.0, 0.35, seed);
  Packing out;
  out.box = gas.box;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, noise);
  const double grow = std::cbrt(0.62 / 0.35);
  for (std::size_t i = 0; i < gas.particles.n_owned; ++i) {
    const Vec3 x = gas.particles.x[i];
    out.particles.add(gas.particles.id[i], grow * gas.particles.radius[i], 1.0, x,
                      {rate * (x.y - 0.5 * gas.box.y) + g(rng), g(rng), g(rng)}, {g(rng), g(rng), g(rng)});
  }
  return out;
}

// A Lees-Edwards box (offset 0.3 L_x) with the dense scene, sheared at `rate`.
inline Simulation sheared_box(Domain dom, double rate, std::uint64_t seed = 21, int n = 600, double noise = 0.3) {
  Packing pk = dense_scene(seed, n, rate, noise);
  PeriodicCell cell(pk.box, {true, true, true});
  cell.enable_lees_edwards(rate, 0.3 * pk.box.x);
  Simulation sim(std::move(pk.particles), cell, frictional(), contact_time() / 50, 0.1, dom);
  sim.set_streaming_profile(rate);
  return sim;
}

// Evaluates CG definitions every `interval` steps (with the pair forces of that step) and keeps
// each evaluation and the engine's whole-box measurement of the same state.
struct Recorder : rheodem::Observer {
  std::vector<cg::CoarseGraining> cgs;
  std::vector<std::vector<cg::Raw>> raws;
  std::vector<Measurement> engine;
  explicit Recorder(const std::vector<cg::Definition>& defs, long every) {
    interval = every;
    for (const auto& d : defs) cgs.emplace_back(d);
    raws.resize(defs.size());
  }
  bool wants_pair_forces() const override { return true; }
  void observe(const Simulation& sim) override {
    engine.push_back(sim.measure_stress());
    for (std::size_t k = 0; k < cgs.size(); ++k) {
      raws[k].push_back(cgs[k].evaluate(sim));
      cgs[k].accumulate(raws[k].back());
    }
  }
};

inline cg::Definition definition(cg::Coordinates c, cg::KernelShape k, double w, std::array<int, 3> n) {
  cg::Definition d;
  d.coordinates = c;
  d.kernel = k;
  d.width = w;
  d.nodes = n;
  return d;
}

// Sum over nodes of field values at slot `slot` of a raw evaluation times the node volume.
inline double integral(const cg::CoarseGraining& g, const cg::Raw& raw, int slot) {
  double s = 0;
  for (std::size_t k = 0; k < g.nodes(); ++k) s += raw.v[k * cg::kRaw + slot];
  return s * g.cell_volume(raw.box);
}

}  // namespace rheodem::cg_test
