// Checkpoint size and the time to capture + write and to read it back, against system size.
// The same dense (phi = 0.64) sheared Lees-Edwards packing as bench/scaling.cpp, run a few
// steps so that the contacts carry tangential springs; prints one line:
//   N=... histories=... bytes=... bytes_per_particle=... write_s=... read_s=...
// Timings are wall time of one write and one read (best of `repeats`), on whatever disk
// holds the current directory.
//   usage: mpirun -np 1 bench_checkpoint_io N [repeats=3]
#include <mpi.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include "analysis/output/checkpoint.hpp"
#include "cases/packing.hpp"
#include "core/work_clock.hpp"
#include "engine/simulation.hpp"

using namespace rheodem;

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  const long n = argc > 1 ? std::atol(argv[1]) : 4096;
  const int repeats = argc > 2 ? std::atoi(argv[2]) : 3;
  Packing gas = random_packing(n, 2.0 / 3.0, 4.0 / 3.0, 1.0, 0.30, 11);
  const double grow = std::cbrt(0.64 / 0.30), rate = 0.316;
  Particles p;
  for (std::size_t i = 0; i < gas.particles.n_owned; ++i)
    p.add(gas.particles.id[i], grow * gas.particles.radius[i], 1.0, gas.particles.x[i], {rate * gas.particles.x[i].y, 0, 0});
  ContactParams cp;
  cp.damping = DampingMode::mass_scaled;
  cp.normal.k1 = cp.normal.k2max = 1e5;
  cp.normal.gamma = 85.628514;
  cp.tangential = {28600, 24.489755, 0.5, 0.5};
  PeriodicCell cell(gas.box, {true, true, true});
  cell.enable_lees_edwards(rate);
  Simulation sim(std::move(p), cell, cp, 1.0190811e-4, 0.1);
  sim.set_streaming_profile(rate);
  sim.run(20);
  const std::string path = "bench_checkpoint_io.h5";
  double write_s = 1e300, read_s = 1e300;
  std::size_t histories = 0;
  for (int r = 0; r < repeats; ++r) {
    auto t0 = std::chrono::steady_clock::now();
    const CheckpointData d = capture_checkpoint(sim);
    write_checkpoint(path, d, MPI_COMM_WORLD);
    write_s = std::min(write_s, seconds_since(t0));
    histories = d.particles.history_store.size();
    t0 = std::chrono::steady_clock::now();
    const CheckpointData back = read_checkpoint(path, MPI_COMM_WORLD);
    read_s = std::min(read_s, seconds_since(t0));
  }
  const auto bytes = std::filesystem::file_size(path);
  std::printf("N=%ld histories=%zu bytes=%ju bytes_per_particle=%.0f write_s=%.4f read_s=%.4f\n", n, histories,
              static_cast<std::uintmax_t>(bytes), double(bytes) / n, write_s, read_s);
  std::filesystem::remove(path);
  MPI_Finalize();
}
