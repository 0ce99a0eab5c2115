#!/usr/bin/env bash
# One-step set-up on a fresh Debian machine: installs what is missing, builds rheodem, then
#   bash cluster/setup.sh run    runs the default scene (cases/simple_shear/default.toml)
#   bash cluster/setup.sh test   runs the test suite (ctest, including 2-rank MPI tests)
# Environment: BUILD_DIR (default build), JOBS (default: all cores), OUT (default scene output),
# RHEODEM_NO_SKIPS=1 (test: a skipped test fails the run, as in CI).
set -euo pipefail
mode=${1:-run}
case "$mode" in run|test) ;; *) echo "usage: $0 run|test" >&2; exit 2 ;; esac
here=$(cd "$(dirname "$0")/.." && pwd)
cd "$here"

packages=(build-essential cmake pkg-config git openmpi-bin libopenmpi-dev libhdf5-openmpi-dev
          libeigen3-dev libgtest-dev libtomlplusplus-dev libcli11-dev
          python3-numpy python3-h5py python3-matplotlib
          libomp-dev  # LLVM's OpenMP runtime: barriers without system calls (cmake/openmp_runtime.cmake)
          slurm-wlm munge)  # slurm-wlm, munge: the single-node SLURM test of the sweep runner
missing=()
for p in "${packages[@]}"; do dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p"); done
if [ ${#missing[@]} -gt 0 ]; then
  echo "installing: ${missing[*]}"
  sudo=""; [ "$(id -u)" = 0 ] || sudo="sudo"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq "${missing[@]}"
fi

build=${BUILD_DIR:-build}
jobs=${JOBS:-$(nproc)}
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release -DRHEODEM_TESTS=$([ "$mode" = test ] && echo ON || echo OFF)
cmake --build "$build" -j "$jobs"

# Open MPI refuses to run as root unless told; CI and containers run as root.
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
if [ "$mode" = test ]; then
  cd "$build"
  # One thread per test process: the thread-count test sets its own 2 threads, and idle OpenMP
  # teams on a loaded 2-core machine make tiny systems crawl.
  log=$(mktemp); trap 'rm -f "$log"' EXIT
  status=0
  OMP_NUM_THREADS=${OMP_NUM_THREADS:-1} ctest --output-on-failure -j 1 | tee "$log" || status=$?
  # A test whose precondition is missing (e.g. SLURM without root) exits 77: ctest says
  # "***Skipped" and counts it as neither passed nor failed. Say how many, and which.
  skipped=$(grep -cE '\*\*\*(Skipped|Not Run)' "$log" || true)
  echo "skipped tests: $skipped"
  grep -E '\*\*\*(Skipped|Not Run)' "$log" | sed 's/^/  /' || true
  if [ "${RHEODEM_NO_SKIPS:-0}" = 1 ] && [ "$skipped" -gt 0 ]; then
    echo "error: $skipped tests skipped; every test must run here (RHEODEM_NO_SKIPS=1)" >&2
    status=1
  fi
  exit $status
else
  "$build"/rheodem run cases/simple_shear/default.toml -o "${OUT:-simple_shear.h5}"
fi
