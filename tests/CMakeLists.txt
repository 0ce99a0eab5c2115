find_package(GTest REQUIRED)

# Skips are reported as skips: every test program exits 77 when a test skipped and none failed
# (tests/test_exit_code.hpp: test_main.cpp, mpi_test_main.cpp and the programs with their own
# main), the shell tests exit 77 when a precondition is missing (tests/slurm_local.sh), and
# ctest counts 77 as "skipped", not "passed". .ci/run prints the count; CI has none.
set(RHEODEM_SKIP_CODE 77)

# One executable per area; MPI-aware tests provide their own main (MPI_Init).
function(rheodem_test name)
  add_executable(${name} ${ARGN} test_main.cpp)
  target_link_libraries(${name} PRIVATE rheodem_engine GTest::gtest)
  add_test(NAME ${name} COMMAND ${name})
endfunction()

rheodem_test(test_contact_laws test_contact_laws.cpp)
rheodem_test(test_neighbor_list test_neighbor_list.cpp)
rheodem_test(test_particles test_particles.cpp)
rheodem_test(test_energy test_energy.cpp)
rheodem_test(test_config test_config.cpp)
rheodem_test(test_lammps_crosscheck test_lammps_crosscheck.cpp)
rheodem_test(test_simple_shear test_simple_shear.cpp)
rheodem_test(test_hard_cases test_hard_cases.cpp)
rheodem_test(test_energy_balance test_energy_balance.cpp)
target_compile_definitions(test_lammps_crosscheck PRIVATE RHEODEM_BENCH_DATA="${CMAKE_SOURCE_DIR}/bench/data")
set_tests_properties(test_config PROPERTIES ENVIRONMENT "RHEODEM_EXE=$<TARGET_FILE:rheodem>;RHEODEM_SOURCE=${CMAKE_SOURCE_DIR}")

add_executable(test_run_file test_run_file.cpp)
target_link_libraries(test_run_file PRIVATE rheodem_engine GTest::gtest)
add_test(NAME test_run_file COMMAND test_run_file)
set(_mpirun ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} 2 --oversubscribe)
add_test(NAME test_run_file_2ranks COMMAND ${_mpirun} $<TARGET_FILE:test_run_file>)
set_tests_properties(test_run_file_2ranks PROPERTIES ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMPI_MCA_rmaps_base_oversubscribe=1")

# The thread team's collectives (threads that work like ranks).
find_package(Threads REQUIRED)
rheodem_test(test_thread_team test_thread_team.cpp)
target_link_libraries(test_thread_team PRIVATE Threads::Threads)

# Domain decomposition: 1 rank vs 2 ranks, migration of histories, sheared images across ranks;
# thread teams against the serial run and against 2 ranks.
add_executable(test_parallel test_parallel.cpp mpi_test_main.cpp)
target_link_libraries(test_parallel PRIVATE rheodem_engine GTest::gtest Threads::Threads)
add_test(NAME test_parallel_2ranks COMMAND ${_mpirun} $<TARGET_FILE:test_parallel>)
set_tests_properties(test_parallel_2ranks PROPERTIES ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMP_NUM_THREADS=1")

# Checkpoint/restart: bitwise continuation after SIGTERM (1 and 2 ranks), another rank count,
# corrupted and foreign files, kill -9 during a write (through the program).
add_executable(test_checkpoint test_checkpoint.cpp)
target_link_libraries(test_checkpoint PRIVATE rheodem_engine GTest::gtest)
# Each rank count runs the tests written for it (the others skip by design when run by hand).
add_test(NAME test_checkpoint COMMAND test_checkpoint --gtest_filter=-*OnAnotherRankCount*)
target_compile_definitions(test_checkpoint PRIVATE RHEODEM_TEST_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
set_tests_properties(test_checkpoint PROPERTIES ENVIRONMENT "RHEODEM_EXE=$<TARGET_FILE:rheodem>;OMP_NUM_THREADS=1")
add_test(NAME test_checkpoint_2ranks COMMAND ${_mpirun} $<TARGET_FILE:test_checkpoint> --gtest_filter=-*KillDuringWrite*)
set_tests_properties(test_checkpoint_2ranks PROPERTIES ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMP_NUM_THREADS=1")
# CG time averages across a restart (1 and 2 ranks), and the split-bottom scene's checkpoints
# (filling and rotation, walls, smooth-wall histories, (r, z) CG; 1 and 2 ranks, another count).
foreach(_t test_checkpoint_cg test_split_bottom_checkpoint)
  add_executable(${_t} ${_t}.cpp mpi_test_main.cpp)
  target_link_libraries(${_t} PRIVATE rheodem_engine GTest::gtest)
  add_test(NAME ${_t} COMMAND ${_t} --gtest_filter=-*OnAnotherRankCount*)
  target_compile_definitions(${_t} PRIVATE RHEODEM_TEST_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
  add_test(NAME ${_t}_2ranks COMMAND ${_mpirun} $<TARGET_FILE:${_t}> --gtest_filter=-*SigtermCheckpoints*)
  set_tests_properties(${_t} ${_t}_2ranks PROPERTIES ENVIRONMENT
    "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMP_NUM_THREADS=1;RHEODEM_EXE=$<TARGET_FILE:rheodem>")
endforeach()
add_test(NAME test_checkpointed_job COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_checkpointed_job.sh $<TARGET_FILE:rheodem> ${CMAKE_SOURCE_DIR})
set_tests_properties(test_checkpointed_job PROPERTIES ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMP_NUM_THREADS=1")
# Sweeps and fits (analysis/fits/least_squares, sweeps/rheology_fit, sweeps/sweep, cluster/).
rheodem_test(test_fits test_fits.cpp)
# Resuming a half-finished local sweep runs only the missing points (cluster/sweep_local.sh).
add_test(NAME test_sweep_resume COMMAND bash ${CMAKE_SOURCE_DIR}/tests/test_sweep_resume.sh $<TARGET_FILE:rheodem> ${CMAKE_SOURCE_DIR})
# A real single-node SLURM (munged, slurmctld, slurmd) runs the tiny sweep as a job array;
# skipped (77) only without the slurm-wlm/munge binaries, which cluster/setup.sh installs.
add_test(NAME test_sweep_slurm COMMAND bash ${CMAKE_SOURCE_DIR}/tests/test_sweep_slurm.sh $<TARGET_FILE:rheodem> ${CMAKE_SOURCE_DIR})
# The same SLURM (tests/slurm_local.sh) signals a cluster/checkpointed_job.sbatch job, which
# checkpoints, requeues itself, resumes and finishes bitwise equal to an uninterrupted run.
add_test(NAME test_checkpointed_job_slurm COMMAND bash ${CMAKE_SOURCE_DIR}/tests/test_checkpointed_job_slurm.sh $<TARGET_FILE:rheodem> ${CMAKE_SOURCE_DIR})
set_tests_properties(test_sweep_resume test_sweep_slurm test_checkpointed_job_slurm PROPERTIES
  ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMP_NUM_THREADS=1" TIMEOUT 300)
# The two SLURM tests each start a single-node SLURM that offers all the machine's cores: under
# `ctest -j` they take turns, so that one's timed signal is not raced by the other's jobs.
set_tests_properties(test_sweep_slurm test_checkpointed_job_slurm PROPERTIES RESOURCE_LOCK local_slurm)
# Under the thread sanitizer the checkpointed jobs shear a shorter run (same checks): the full
# one takes minutes there.
if("thread" IN_LIST RHEODEM_SANITIZE)
  foreach(_t test_checkpointed_job test_checkpointed_job_slurm)
    get_test_property(${_t} ENVIRONMENT _env)
    set_tests_properties(${_t} PROPERTIES ENVIRONMENT "${_env};RHEODEM_TEST_SHEAR_STRAIN=10.0")
  endforeach()
endif()
# Coarse graining: serial physics tests, and 2 ranks vs serial plus the parallel HDF5 output.
rheodem_test(test_cg test_cg.cpp)
add_executable(test_cg_parallel test_cg_parallel.cpp mpi_test_main.cpp)
target_link_libraries(test_cg_parallel PRIVATE rheodem_engine GTest::gtest)
add_test(NAME test_cg_parallel_2ranks COMMAND ${_mpirun} $<TARGET_FILE:test_cg_parallel>)
set_tests_properties(test_cg_parallel_2ranks PROPERTIES ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMP_NUM_THREADS=1")
# Split-bottom cell: wedge images, wall particles, smooth walls, band fit.
rheodem_test(test_wedge test_wedge.cpp)
rheodem_test(test_wall_torque test_wall_torque.cpp)
add_executable(test_wedge_parallel test_wedge_parallel.cpp mpi_test_main.cpp)
target_link_libraries(test_wedge_parallel PRIVATE rheodem_engine GTest::gtest)
add_test(NAME test_wedge_parallel_2ranks COMMAND ${_mpirun} $<TARGET_FILE:test_wedge_parallel>)
set_tests_properties(test_wedge_parallel_2ranks PROPERTIES ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMP_NUM_THREADS=1")

# Against LAMMPS over 6000 steps of SS4096 at constant volume (tests/data/README.md).
add_executable(test_lammps_dynamics test_lammps_dynamics.cpp mpi_test_main.cpp)
target_link_libraries(test_lammps_dynamics PRIVATE rheodem_engine GTest::gtest)
target_compile_definitions(test_lammps_dynamics PRIVATE RHEODEM_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
add_test(NAME test_lammps_dynamics COMMAND test_lammps_dynamics)
set_tests_properties(test_lammps_dynamics PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=1")

# The fuzz corpora replayed through the fuzz targets' entry points in this (gcc) build.
foreach(_target config checkpoint)
  add_executable(test_fuzz_replay_${_target} fuzz/replay.cpp fuzz/fuzz_${_target}.cpp)
  target_link_libraries(test_fuzz_replay_${_target} PRIVATE rheodem_engine)
  add_test(NAME test_fuzz_replay_${_target}
           COMMAND test_fuzz_replay_${_target} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus_${_target})
endforeach()

# A short split-bottom run: the shear band forms between the inner wall and the split.
add_executable(test_split_bottom_band test_split_bottom_band.cpp mpi_test_main.cpp)
target_link_libraries(test_split_bottom_band PRIVATE rheodem_engine GTest::gtest)
target_compile_definitions(test_split_bottom_band PRIVATE RHEODEM_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
add_test(NAME test_split_bottom_band COMMAND test_split_bottom_band)
set_tests_properties(test_split_bottom_band PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=1")

# Every pair-kernel instruction set against the scalar kernel on SS4096 (bench/data).
rheodem_test(test_kernel_isa test_kernel_isa.cpp)
target_compile_definitions(test_kernel_isa PRIVATE RHEODEM_BENCH_DATA="${CMAKE_SOURCE_DIR}/bench/data")
# The target-error stop (steady.target_error): early stop on loose targets, the cap on impossible
# ones, the same decision after a restart (tests/test_target_error.sh, ~15 s).
add_test(NAME test_target_error COMMAND bash ${CMAKE_SOURCE_DIR}/tests/test_target_error.sh $<TARGET_FILE:rheodem> ${CMAKE_SOURCE_DIR})
set_tests_properties(test_target_error PROPERTIES ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMP_NUM_THREADS=1" TIMEOUT 120)
# A sweep that spans machines: points whose row the sweep's table holds are skipped, the others
# run and record their rows, an interrupted point resumes from its checkpoint (tests/test_sweep_table.sh).
add_test(NAME test_sweep_table COMMAND bash ${CMAKE_SOURCE_DIR}/tests/test_sweep_table.sh $<TARGET_FILE:rheodem> ${CMAKE_SOURCE_DIR})
set_tests_properties(test_sweep_table PROPERTIES ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMP_NUM_THREADS=1" TIMEOUT 300)
# The C_jamming coordination model recovers the constants of synthetic data written independently.
rheodem_test(test_c_model_fit test_c_model_fit.cpp)
# The split-bottom band table (tools/split_bottom_bands_table.py) on a short coarse run.
add_test(NAME test_split_bottom_bands COMMAND bash ${CMAKE_SOURCE_DIR}/tests/test_split_bottom_bands.sh $<TARGET_FILE:rheodem> ${CMAKE_SOURCE_DIR})
set_tests_properties(test_split_bottom_bands PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=1" TIMEOUT 300)

# The re-execution on transparent huge pages: obeyed opt-outs, the same arguments, the same
# trajectory on 1 and 2 ranks (tests/test_huge_pages.sh, ~10 s).
add_test(NAME test_huge_pages COMMAND bash ${CMAKE_SOURCE_DIR}/tests/test_huge_pages.sh $<TARGET_FILE:rheodem> ${CMAKE_SOURCE_DIR})
set_tests_properties(test_huge_pages PROPERTIES ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMP_NUM_THREADS=1" TIMEOUT 120)

# Threads that work like ranks through the program: 2 threads bitwise the run of 2 ranks, shared
# threads bitwise one thread, the team's checkpoints continued on threads and on ranks
# (tests/test_thread_domains.sh, ~10 s).
add_test(NAME test_thread_domains COMMAND bash ${CMAKE_SOURCE_DIR}/tests/test_thread_domains.sh $<TARGET_FILE:rheodem> ${CMAKE_SOURCE_DIR})
set_tests_properties(test_thread_domains PROPERTIES ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1" TIMEOUT 180)

# Under the thread sanitizer the thread-domain runs use a smaller split-bottom cell (same checks;
# the full one takes two of the three minutes there).
if("thread" IN_LIST RHEODEM_SANITIZE)
  get_test_property(test_thread_domains ENVIRONMENT _env)
  set_tests_properties(test_thread_domains PROPERTIES ENVIRONMENT "${_env};RHEODEM_TEST_SMALL_SCENES=1")
endif()

# Every test: exit 77 means skipped.
get_property(_all_tests DIRECTORY PROPERTY TESTS)
set_tests_properties(${_all_tests} PROPERTIES SKIP_RETURN_CODE ${RHEODEM_SKIP_CODE})
