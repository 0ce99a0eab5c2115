#pragma once
// The command line's runs on threads that work like ranks (parallel.threads; the team itself:
// parallel/thread_team.hpp): whether a run uses them, and the launcher that runs a scene's
// driver on every member.
#include <memory>
#include <string>
#include <vector>

#include "analysis/output/checkpoint.hpp"
#include "analysis/output/run_file.hpp"
#include "analysis/output/run_guard.hpp"
#include "cases/scene_config.hpp"
#include "core/config.hpp"
#include "core/threads.hpp"
#include "parallel/domain.hpp"
#include "parallel/thread_team.hpp"

namespace rheodem {

// parallel.threads: whether this run's threads work like ranks, each on a sub-box of its own
// (parallel/thread_team.hpp). On one MPI rank with several threads unless "shared" is asked for.
inline bool threads_as_domains(const SceneConfig& scene, int mpi_ranks) {
  if (omp_threads() < 2 || scene.threads == "shared") return false;
  if (mpi_ranks == 1) return true;
  if (scene.threads == "domains")
    throw ConfigError("config key 'parallel.threads' = \"domains\" needs one MPI rank, this run has " +
                      std::to_string(mpi_ranks) + ": use \"shared\" or \"auto\" (shared on several ranks)");
  return false;
}

// run(domain, file, options) on a thread team of omp_threads() members that work like ranks
// (ThreadTeam::run: member 0 on this thread, a member's exception rethrown here): member 0 alone
// holds the output file (the others' observers compute the same global values and offer their
// particles to it). A restart hands each member its own part of the checkpoint. Returns member
// 0's result.
template <class Result, class Run>
Result run_on_thread_team(const SceneConfig& scene, const std::shared_ptr<RunFile>& file, const RunOptions& options,
                          const Run& run) {
  const int n = omp_threads();
  auto team = std::make_shared<ThreadTeam>(n);
  Result result{};
  try {
    team->run([&](int me) {
      set_omp_threads(1);  // a member is one thread, as a rank is
      RunOptions mine = options;
      if (options.restart) mine.restart = std::make_shared<CheckpointData>(member_part(*options.restart, me, n));
      Result r = run(Domain(team, me, scene.ranks, scene.balance, scene.balance_by_time), me == 0 ? file : nullptr, mine);
      if (me == 0) result = std::move(r);
    });
  } catch (...) {
    set_omp_threads(n);
    throw;
  }
  set_omp_threads(n);
  return result;
}

// The threads' grid, as the header prints it.
inline void print_team_grid(const SceneConfig& scene) {
  const Domain d(std::make_shared<ThreadTeam>(omp_threads()), 0, scene.ranks);
  std::printf("domain decomposition: %d x %d x %d threads\n", d.dims()[0], d.dims()[1], d.dims()[2]);
}

}  // namespace rheodem
