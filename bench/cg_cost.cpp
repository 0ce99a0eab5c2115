// Cost of coarse graining against the time step, on a dense sheared Lees-Edwards box of 4096
// polydisperse spheres (d = 1, w = 2, phi ~ 0.62, contacts at rest on ~6 per particle).
//   bench_cg_cost [particles]                     one rank
//   mpirun -np 2 --oversubscribe bench_cg_cost    two ranks
// Prints, per CG definition: milliseconds per evaluation (deposit + reduction), its ratio to one
// time step, and the overhead of live CG every 100 steps and at the default interval
// (cg::Definition::interval), measured as the extra run time of 4000 steps with the observer
// (includes the steps that keep their pair forces).
// Timings on a shared machine are noisy: repeat and read the ratios, not the digits.
#include <mpi.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <random>

#include "analysis/cg/cg.hpp"
#include "cases/packing.hpp"
#include "contact/parameter_helpers.hpp"
#include "engine/simulation.hpp"

using namespace rheodem;

namespace {

double now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

Simulation make(Domain dom, int n) {
  Packing gas = random_packing(n, 2.0 / 3.0, 4.0 / 3.0, 1.0, 0.35, 11);
  const double grow = std::cbrt(0.62 / 0.35), rate = 0.1;
  Particles p;
  std::mt19937_64 rng(1);
  std::normal_distribution<double> g(0.0, 0.05);
  for (std::size_t i = 0; i < gas.particles.n_owned; ++i) {
    const Vec3 x = gas.particles.x[i];
    p.add(gas.particles.id[i], grow * gas.particles.radius[i], 1.0, x, {rate * (x.y - 0.5 * gas.box.y) + g(rng), g(rng), g(rng)});
  }
  ContactParams cp;
  cp.normal.k1 = cp.normal.k2max = 1e5;
  const double meff = 0.5 * sphere_mass(0.5, 1.0);
  cp.normal.gamma = dashpot_for_restitution(1e5, 0.5, meff);
  cp.tangential = {0.286e5, 0.286 * cp.normal.gamma, 0.3, 0.3};
  PeriodicCell cell(gas.box, {true, true, true});
  cell.enable_lees_edwards(rate, 0.0);
  const double tc = std::numbers::pi * std::sqrt(meff / 1e5);
  Simulation sim(std::move(p), cell, cp, tc / 50, 0.1, dom);
  sim.set_streaming_profile(rate);
  return sim;
}

struct Keeper : rheodem::Observer {  // keeps pair forces on its steps, does nothing else
  explicit Keeper(long every) { interval = every; }
  bool wants_pair_forces() const override { return true; }
  void observe(const Simulation&) override {}
};

}  // namespace

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  setvbuf(stdout, nullptr, _IOLBF, 0);
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  const int n = argc > 1 ? std::atoi(argv[1]) : 4096;
  {
    Domain dom = size > 1 ? Domain(MPI_COMM_WORLD, {0, 0, 0}) : Domain{};
    Simulation sim = make(dom, n);
    sim.run(3000);  // relax the overlaps of the grown packing
    const Vec3 L = sim.cell().length();
    auto def = [&](cg::Coordinates c, std::array<int, 3> nodes, const char* name) {
      cg::Definition d;
      d.name = name;
      d.coordinates = c;
      d.width = 0.5;
      d.nodes = nodes;
      if (c == cg::Coordinates::rz) {
        d.lo = {0, 0, 0};
        d.hi = {0.5 * L.x - 1.5, 0, L.z};
        d.axis_x = 0.5 * L.x;
        d.axis_y = 0.5 * L.y;
      }
      return d;
    };
    const std::vector<cg::Definition> defs = {def(cg::Coordinates::zero_d, {1, 1, 1}, "0d"),
                                              def(cg::Coordinates::y, {1, 30, 1}, "y30"),
                                              def(cg::Coordinates::rz, {20, 1, 20}, "rz20x20"),
                                              def(cg::Coordinates::xyz, {16, 16, 16}, "xyz16")};
    const long steps = 2000;
    MPI_Barrier(MPI_COMM_WORLD);
    double t0 = now();
    sim.run(steps);
    const double step_s = (now() - t0) / steps;
    // The stored-force path alone, every 100 steps.
    auto keeper = std::make_shared<Keeper>(100);
    sim.add_observer(keeper);
    MPI_Barrier(MPI_COMM_WORLD);
    t0 = now();
    sim.run(steps);
    const double keep_s = (now() - t0) / steps;
    sim.clear_controls_and_observers();
    const double coordination = sim.measure_stress().coordination;  // collective: all ranks
    if (rank == 0)
      std::printf("%d particles, %d rank(s), %.1f contacts per particle: one step %.3g ms; keeping pair forces "
                  "every 100 steps: %+.2g%% run time\n",
                  n, size, coordination, 1e3 * step_s, 100 * (keep_s / step_s - 1));
    if (rank == 0)
      std::printf("%-8s %12s %10s %12s %12s\n", "cg", "ms/eval", "steps/eval", "live@100 %",
                  ("live@" + std::to_string(cg::Definition{}.interval) + " %").c_str());
    for (const cg::Definition& d : defs) {
      cg::CoarseGraining g(d);
      sim.add_observer(keeper);
      while (sim.step_count() % 100 != 0) sim.step();  // a step that keeps its pair forces
      MPI_Barrier(MPI_COMM_WORLD);
      const int reps = 10;
      t0 = now();
      for (int r = 0; r < reps; ++r) g.accumulate(g.evaluate(sim));
      const double eval_s = (now() - t0) / reps;
      sim.clear_controls_and_observers();
      double live_pct[2];
      for (int k = 0; k < 2; ++k) {
        cg::Definition every = d;
        every.interval = k == 0 ? 100 : cg::Definition{}.interval;
        auto live = std::make_shared<cg::Observer>(every, nullptr, sim.step_count());
        sim.add_observer(live);
        MPI_Barrier(MPI_COMM_WORLD);
        t0 = now();
        sim.run(2 * steps);
        live_pct[k] = 100 * ((now() - t0) / (2 * steps) / step_s - 1);
        sim.clear_controls_and_observers();
      }
      if (rank == 0)
        std::printf("%-8s %12.3g %10.3g %12.2g %12.2g\n", d.name.c_str(), 1e3 * eval_s, eval_s / step_s, live_pct[0],
                    live_pct[1]);
    }
  }
  MPI_Finalize();
  return 0;
}
