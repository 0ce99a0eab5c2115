cmake_minimum_required(VERSION 3.20)
project(rheodem VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG -fno-math-errno")

option(RHEODEM_OPENMP "Thread contact forces with OpenMP" ON)
option(RHEODEM_TESTS "Build the GoogleTest suite" ON)
option(RHEODEM_BENCH "Build the benchmark programs in bench/" ON)
option(RHEODEM_NATIVE "Optimise for this machine's CPU (-march=native)" OFF)
set(RHEODEM_SANITIZE "" CACHE STRING "Sanitizers: address;undefined or thread")
option(RHEODEM_FUZZ "Build the libFuzzer targets in tests/fuzz (clang; implies ASan + UBSan)" OFF)

find_package(MPI REQUIRED COMPONENTS C CXX)
set(HDF5_PREFER_PARALLEL ON)
find_package(HDF5 REQUIRED COMPONENTS C)
if(NOT HDF5_IS_PARALLEL)
  message(FATAL_ERROR "rheodem needs parallel HDF5 (Debian: libhdf5-openmpi-dev)")
endif()
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(tomlplusplus REQUIRED)
find_package(CLI11 REQUIRED)
set(RHEODEM_OPENMP_RUNTIME "auto" CACHE STRING
    "OpenMP runtime of a GCC build: auto (LLVM's libomp where installed, else GCC's libgomp), llvm or gnu")
set(RHEODEM_OPENMP_RUNTIME_NAME "none")
if(RHEODEM_OPENMP)
  find_package(OpenMP REQUIRED COMPONENTS CXX)
  include(cmake/openmp_runtime.cmake)
endif()

# -ffp-contract=off: no fused multiply-adds, so every vector width of the pair kernel and every
# -march give the scalar code's rounding (contact/kernel_isa.hpp). -Wno-psabi: the kernel's
# AVX vectors never cross a call (all inlined), so GCC's note on their calling convention is moot.
add_compile_options(-Wall -Wextra -Wno-unknown-pragmas -ffp-contract=off -Wno-psabi)
if(RHEODEM_NATIVE)
  add_compile_options(-march=native)
endif()
if(RHEODEM_SANITIZE)
  string(REPLACE ";" "," _san "${RHEODEM_SANITIZE}")
  add_compile_options(-fsanitize=${_san} -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${_san})
endif()

if(RHEODEM_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
endif()

# The commit the program is built from, described again at every build (cmake/git_version.cmake):
# a run file's /build git then names the code that ran, also after commits since configuring.
set(RHEODEM_GIT_HEADER ${CMAKE_BINARY_DIR}/generated/rheodem_git.hpp)
add_custom_target(rheodem_git_version
                  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${CMAKE_SOURCE_DIR} -DOUT=${RHEODEM_GIT_HEADER}
                          -P ${CMAKE_SOURCE_DIR}/cmake/git_version.cmake
                  BYPRODUCTS ${RHEODEM_GIT_HEADER}
                  COMMENT "Describing the git commit" VERBATIM)

# The engine library: everything but main(), so tests link the same code the program runs.
# Sources by layer, bottom to top (docs/contributing.md, "Layers"; ctest layering checks it).
add_library(rheodem_engine STATIC
  core/config.cpp
  core/config_keys.cpp
  core/huge_pages.cpp
  core/neighbor_list.cpp
  core/particles.cpp
  core/periodic_cell.cpp
  core/wrap.cpp
  contact/kernel_isa.cpp
  parallel/domain.cpp
  parallel/exchange.cpp
  parallel/halo.cpp
  parallel/migration.cpp
  parallel/shared_mailbox.cpp
  parallel/thread_team.cpp
  engine/progress.cpp
  engine/simulation.cpp
  engine/wide_integrator.cpp
  boundaries/stress_control.cpp
  boundaries/walls.cpp
  analysis/cg/cg.cpp
  analysis/cg/cg_checkpoint.cpp
  analysis/cg/cg_config.cpp
  analysis/cg/cg_post.cpp
  analysis/fits/least_squares.cpp
  analysis/output/checkpoint.cpp
  analysis/output/run_file.cpp
  analysis/output/run_guard.cpp
  analysis/output/steady_reader.cpp
  analysis/series/target_error.cpp
  analysis/series/time_series.cpp
  cases/packing.cpp
  cases/scene_config.cpp
  cases/simple_shear/simple_shear.cpp
  cases/split_bottom/erf_fit.cpp
  cases/split_bottom/split_bottom.cpp
  cases/split_bottom/split_bottom_checkpoint.cpp
  cases/split_bottom/split_bottom_config.cpp
  cases/split_bottom/split_bottom_fields.cpp
  cases/split_bottom/split_bottom_output.cpp
  sweeps/rheology_fit.cpp
  sweeps/sweep.cpp
  sweeps/sweep_commands.cpp
  sweeps/sweep_table.cpp
)
target_include_directories(rheodem_engine PUBLIC ${CMAKE_SOURCE_DIR} ${HDF5_INCLUDE_DIRS})
target_compile_definitions(rheodem_engine PUBLIC RHEODEM_VERSION="${PROJECT_VERSION}" ${HDF5_DEFINITIONS})
target_link_libraries(rheodem_engine PUBLIC MPI::MPI_CXX ${HDF5_C_LIBRARIES} Eigen3::Eigen
                      tomlplusplus::tomlplusplus)
if(RHEODEM_OPENMP)
  target_link_libraries(rheodem_engine PUBLIC rheodem_openmp)
endif()
target_compile_definitions(rheodem_engine PUBLIC RHEODEM_OPENMP_RUNTIME_NAME="${RHEODEM_OPENMP_RUNTIME_NAME}")

add_executable(rheodem app/main.cpp)
target_link_libraries(rheodem PRIVATE rheodem_engine CLI11::CLI11)
target_include_directories(rheodem PRIVATE ${CMAKE_BINARY_DIR}/generated)
add_dependencies(rheodem rheodem_git_version)
include(cmake/install_rules.cmake)

if(RHEODEM_BENCH)
  add_executable(bench_neighbor_cost bench/neighbor_cost.cpp)
  target_link_libraries(bench_neighbor_cost PRIVATE rheodem_engine)
  add_executable(bench_cg_cost bench/cg_cost.cpp)
  target_link_libraries(bench_cg_cost PRIVATE rheodem_engine)
  add_executable(bench_scaling bench/scaling.cpp)
  target_link_libraries(bench_scaling PRIVATE rheodem_engine)
  add_executable(bench_cache_line_claims bench/cache_line_claims.cpp)
  target_link_libraries(bench_cache_line_claims PRIVATE rheodem_engine)
  add_executable(bench_core_to_core bench/core_to_core.cpp)
  find_package(Threads REQUIRED)
  target_link_libraries(bench_core_to_core PRIVATE Threads::Threads)
  add_executable(bench_memory_latency bench/memory_latency.cpp)
  add_executable(bench_omp_overhead bench/omp_overhead.cpp)
  target_link_libraries(bench_omp_overhead PRIVATE rheodem_engine)
  add_executable(bench_thread_layout bench/thread_layout.cpp)
  target_link_libraries(bench_thread_layout PRIVATE rheodem_engine)
  add_executable(bench_thread_domains bench/thread_domains.cpp)
  target_link_libraries(bench_thread_domains PRIVATE rheodem_engine Threads::Threads)
  add_executable(bench_checkpoint_io bench/checkpoint_io.cpp)
  target_link_libraries(bench_checkpoint_io PRIVATE rheodem_engine)
endif()

if(RHEODEM_TESTS)
  enable_testing()
  add_subdirectory(tests)
  include(cmake/project_checks.cmake)
endif()
if(RHEODEM_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
