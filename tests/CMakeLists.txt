find_package(GTest REQUIRED)

# One executable per area; MPI-aware tests provide their own main (MPI_Init).
function(rheodem_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE rheodem_engine GTest::gtest GTest::gtest_main)
  add_test(NAME ${name} COMMAND ${name})
endfunction()

rheodem_test(test_contact_laws test_contact_laws.cpp)
rheodem_test(test_neighbor_list test_neighbor_list.cpp)
rheodem_test(test_energy test_energy.cpp)
rheodem_test(test_config test_config.cpp)
rheodem_test(test_lammps_crosscheck test_lammps_crosscheck.cpp)
rheodem_test(test_simple_shear test_simple_shear.cpp)
target_compile_definitions(test_lammps_crosscheck PRIVATE RHEODEM_SHARED_BENCH="${CMAKE_SOURCE_DIR}/../shared/bench")
set_tests_properties(test_config PROPERTIES ENVIRONMENT "RHEODEM_EXE=$<TARGET_FILE:rheodem>;RHEODEM_SOURCE=${CMAKE_SOURCE_DIR}")

add_executable(test_run_file test_run_file.cpp)
target_link_libraries(test_run_file PRIVATE rheodem_engine GTest::gtest)
add_test(NAME test_run_file COMMAND test_run_file)
set(_mpirun ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} 2 --oversubscribe)
add_test(NAME test_run_file_2ranks COMMAND ${_mpirun} $<TARGET_FILE:test_run_file>)
set_tests_properties(test_run_file_2ranks PROPERTIES ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMPI_MCA_rmaps_base_oversubscribe=1")

# Domain decomposition: 1 rank vs 2 ranks, migration of histories, sheared images across ranks.
add_executable(test_parallel test_parallel.cpp)
target_link_libraries(test_parallel PRIVATE rheodem_engine GTest::gtest)
add_test(NAME test_parallel_2ranks COMMAND ${_mpirun} $<TARGET_FILE:test_parallel>)
set_tests_properties(test_parallel_2ranks PROPERTIES ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMP_NUM_THREADS=1")

# Split-bottom cell: wedge images, wall particles, smooth walls, band fit.
rheodem_test(test_wedge test_wedge.cpp)
add_executable(test_wedge_parallel test_wedge_parallel.cpp)
target_link_libraries(test_wedge_parallel PRIVATE rheodem_engine GTest::gtest)
add_test(NAME test_wedge_parallel_2ranks COMMAND ${_mpirun} $<TARGET_FILE:test_wedge_parallel>)
set_tests_properties(test_wedge_parallel_2ranks PROPERTIES ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMP_NUM_THREADS=1")
