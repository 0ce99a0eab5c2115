#!/bin/bash
# Coarse split-bottom cell on 1 and 2 ranks (too long for ctest: a few minutes on a shared
# 2-core machine). Checks that a shear band forms whose centre at the surface lies between the
# inner cylinder and the split, and that both runs keep the same number of particles.
#   tests/split_bottom_band.sh [BUILD_DIR] [OUT_DIR]
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$here/build}
out=${2:-/tmp/split_bottom_band}
mkdir -p "$out"
export OMP_NUM_THREADS=1 OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
short=(--set run.time=1.0 --set measure.start_time=0.4)
"$build/rheodem" run "$here/cases/split_bottom/coarse.toml" "${short[@]}" -o "$out/np1.h5" > "$out/np1.log"
mpirun -np 2 --oversubscribe "$build/rheodem" run "$here/cases/split_bottom/coarse.toml" "${short[@]}" \
  --set parallel.ranks_x=2 -o "$out/np2.h5" > "$out/np2.log"
/usr/bin/python3 - "$out/np1.h5" "$out/np2.h5" <<'PY'
import sys, h5py
counts = []
for path in sys.argv[1:]:
    a = h5py.File(path, "r")["split_bottom"].attrs
    rc, err, ri, rs = a["surface_centre"], a["surface_centre_err"], a["inner_radius"], a["split_radius"]
    print(f"{path}: N = {int(a['grains'])} + {int(a['wall_particles'])} walls, {int(a['final_count'])} at the end; "
          f"surface R_c = {rc:.4f} +- {err:.4f} m, W = {a['surface_width']:.4f} m; "
          f"{a['particle_steps_per_second']:.3g} particle-steps/s")
    assert ri < rc < rs, f"band centre at the surface {rc} not between R_i = {ri} and R_s = {rs}"
    assert a["final_count"] == a["grains"] + a["wall_particles"], "particles lost or duplicated"
    counts.append(a["final_count"])
assert counts[0] == counts[1], f"1 and 2 ranks differ in particle count: {counts}"
print("split-bottom band check passed")
PY
