#pragma once
// The command line's runs on threads that work like ranks (parallel.threads; the team itself:
// parallel/thread_team.hpp): whether a run uses them, and the launcher that runs a scene's
// driver on every member.
#include <exception>
#include <memory>
#include <string>
#include <thread>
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

// run(domain, file, options) on a thread team of omp_threads() members that work like ranks,
// member 0 on this thread: it alone holds the output file (the others' observers compute the
// same global values and offer their particles to it). A restart hands each member its own part
// of the checkpoint. Returns member 0's result. A member that throws ends the others' waits
// (ThreadTeam::abandon); its exception is rethrown here, the lowest member's first.
template <class Result, class Run>
Result run_on_thread_team(const SceneConfig& scene, const std::shared_ptr<RunFile>& file, const RunOptions& options,
                          const Run& run) {
  const int n = omp_threads();
  auto team = std::make_shared<ThreadTeam>(n);
  std::vector<std::exception_ptr> errors(n);
  Result result{};
  auto member = [&](int me) {
    set_omp_threads(1);  // a member is one thread, as a rank is
    try {
      RunOptions mine = options;
      if (options.restart) mine.restart = std::make_shared<CheckpointData>(member_part(*options.restart, me, n));
      Result r = run(Domain(team, me, scene.ranks, scene.balance, scene.balance_by_time), me == 0 ? file : nullptr, mine);
      if (me == 0) result = std::move(r);
    } catch (...) {
      errors[me] = std::current_exception();
      team->abandon();
    }
  };
  std::vector<std::thread> others;
  for (int me = 1; me < n; ++me) others.emplace_back(member, me);
  member(0);
  for (std::thread& t : others) t.join();
  set_omp_threads(n);
  for (const std::exception_ptr& e : errors) {
    if (!e) continue;
    try {
      std::rethrow_exception(e);
    } catch (const TeamAbandoned&) {
      continue;  // the cause is another member's exception
    }
  }
  return result;
}

// The threads' grid, as the header prints it.
inline void print_team_grid(const SceneConfig& scene) {
  const Domain d(std::make_shared<ThreadTeam>(omp_threads()), 0, scene.ranks);
  std::printf("domain decomposition: %d x %d x %d threads\n", d.dims()[0], d.dims()[1], d.dims()[2]);
}

}  // namespace rheodem
