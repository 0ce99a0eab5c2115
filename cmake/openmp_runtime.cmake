# Which OpenMP runtime the threads run on (RHEODEM_OPENMP_RUNTIME), as the target rheodem_openmp.
#
# GCC's own runtime, libgomp, ends every barrier with a futex system call, whether or not a
# thread sleeps on it; a parallel region costs two. Where system calls are slow (virtual
# machines: about 1 us each on the development VM) that is 2.3 us per region and 1.1 us per
# barrier, against 0.4 and 0.2 us with LLVM's libomp, which spins (bench/omp_overhead.cpp). The
# step has several regions, so a GCC build links libomp where it is installed (Debian:
# libomp-dev): GCC's compiled OpenMP calls the GOMP_* entry points, which libomp provides.
# Clang builds use libomp anyway; sanitizer builds keep the compiler's runtime (TSan's Archer
# tool is for libomp, and GCC's TSan build is checked with libgomp).
# RHEODEM_OPENMP_RUNTIME_NAME: what `rheodem run` prints and records in /build.
add_library(rheodem_openmp INTERFACE)
set(RHEODEM_OPENMP_RUNTIME_NAME "none")
set(_allowed auto llvm gnu)
if(NOT RHEODEM_OPENMP_RUNTIME IN_LIST _allowed)
  message(FATAL_ERROR "RHEODEM_OPENMP_RUNTIME = '${RHEODEM_OPENMP_RUNTIME}': allowed are auto, llvm, gnu")
endif()
set(_use_libomp OFF)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND NOT RHEODEM_OPENMP_RUNTIME STREQUAL "gnu" AND NOT RHEODEM_SANITIZE)
  find_library(RHEODEM_LIBOMP NAMES omp libomp.so.5
               PATHS /usr/lib/llvm-19/lib /usr/lib/llvm-18/lib /usr/lib/llvm-17/lib /usr/lib/llvm-16/lib
                     /usr/lib/llvm-15/lib /usr/lib/llvm-14/lib)
  if(RHEODEM_LIBOMP)
    set(_use_libomp ON)
  elseif(RHEODEM_OPENMP_RUNTIME STREQUAL "llvm")
    message(FATAL_ERROR "RHEODEM_OPENMP_RUNTIME = llvm, but LLVM's libomp was not found (Debian: apt-get install libomp-dev)")
  endif()
elseif(RHEODEM_OPENMP_RUNTIME STREQUAL "llvm" AND NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "RHEODEM_OPENMP_RUNTIME = llvm needs GCC without sanitizers, or clang (have ${CMAKE_CXX_COMPILER_ID})")
endif()
if(_use_libomp)
  find_package(Threads REQUIRED)
  target_compile_options(rheodem_openmp INTERFACE -fopenmp)
  target_link_libraries(rheodem_openmp INTERFACE ${RHEODEM_LIBOMP} Threads::Threads)
  set(RHEODEM_OPENMP_RUNTIME_NAME "llvm-libomp")
  message(STATUS "OpenMP runtime: LLVM libomp (${RHEODEM_LIBOMP})")
else()
  target_link_libraries(rheodem_openmp INTERFACE OpenMP::OpenMP_CXX)
  if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    set(RHEODEM_OPENMP_RUNTIME_NAME "llvm-libomp")
  else()
    set(RHEODEM_OPENMP_RUNTIME_NAME "gnu-libgomp")
  endif()
  message(STATUS "OpenMP runtime: the compiler's (${RHEODEM_OPENMP_RUNTIME_NAME})")
endif()
