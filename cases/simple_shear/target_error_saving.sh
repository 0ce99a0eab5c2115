#!/usr/bin/env bash
# What the target-error stop saves against a fixed strain, at equal errors, on a tiny sweep:
#   bash cases/simple_shear/target_error_saving.sh [OUT_DIR]
# Four points (512 spheres, w = 2, I = 0.01 and 0.1 x p* = 0.01 and 0.05), targets
# {mu = 0.02, phi = 0.002, C = 0.005}, minimum window 0.5 after steady.min_strain = 0.5, cap 10.
# 1. Each point runs with the targets and stops where its errors meet them (strain S_i).
# 2. A fixed-strain sweep that meets the same targets at every point needs the largest S_i at
#    every point; each point is run to that strain (window from 0.5 to the end, as with targets)
#    and its errors are checked against the targets.
# The saving is 1 - (sum of the target runs' shear steps) / (sum of the fixed runs' shear steps).
# About a minute on one core. Runs whose file is in OUT_DIR already are not repeated.
set -euo pipefail
RHEODEM=${RHEODEM:-build/rheodem}
out=${1:-$(mktemp -d)}
mkdir -p "$out"
targets='{mu = 0.02, phi = 0.002, C = 0.005}'
common=(cases/simple_shear/default.toml --set particles.count=512 --set steady.min_strain=0.5 --set output.quiet=true
        --set output.snapshot_strain=0)
attrs() { /usr/bin/python3 -c "
import sys, h5py
a = h5py.File(sys.argv[1], 'r')['steady'].attrs
print(' '.join(str(a[k].decode() if isinstance(a[k], bytes) else a[k]) for k in sys.argv[2:]))" "$@"; }
points=("0.01 0.01" "0.01 0.05" "0.1 0.01" "0.1 0.05")
s_max=0
for p in "${points[@]}"; do
  read -r I ps <<< "$p"
  f=$out/target_I${I}_ps${ps}.h5
  [ -f "$f" ] || "$RHEODEM" run "${common[@]}" --set shear.inertial_number=$I --set shear.p_star=$ps --set run.strain=10 \
    --set steady.window_strain=0.5 --set "steady.target_error=$targets" -o "$f" > /dev/null
  read -r why end steps mu phi C <<< "$(attrs "$f" stopped_by window_end_strain shear_steps mu_rel_err phi_rel_err C_rel_err)"
  echo "target I=$I p*=$ps: $why at strain $end, $steps steps, relative errors mu $mu phi $phi C $C"
  s_max=$(awk -v a="$s_max" -v b="$end" 'BEGIN { print (b > a ? b : a) }')
done
s_max=$(awk -v s="$s_max" 'BEGIN { printf "%.2f", s + 0.005 }')   # rounded up
echo "fixed strain needed for the targets at every point: $s_max"
for p in "${points[@]}"; do
  read -r I ps <<< "$p"
  f=$out/fixed_I${I}_ps${ps}.h5
  window=$(awk -v s="$s_max" 'BEGIN { printf "%.2f", s - 0.5 }')
  [ -f "$f" ] || "$RHEODEM" run "${common[@]}" --set shear.inertial_number=$I --set shear.p_star=$ps --set run.strain=$s_max \
    --set steady.window_strain=$window -o "$f" > /dev/null
  read -r steps mu phi C <<< "$(attrs "$f" shear_steps mu_rel_err phi_rel_err C_rel_err)"
  meets=$(awk -v m="$mu" -v p="$phi" -v c="$C" 'BEGIN { print (m <= 0.02 && p <= 0.002 && c <= 0.005) ? "meets" : "MISSES" }')
  echo "fixed  I=$I p*=$ps: strain $s_max, $steps steps, relative errors mu $mu phi $phi C $C ($meets the targets)"
done
/usr/bin/python3 - "$out" <<'PY'
import glob, sys, h5py
steps = lambda kind: sum(h5py.File(f, "r")["steady"].attrs["shear_steps"] for f in glob.glob(f"{sys.argv[1]}/{kind}_*.h5"))
t, f = steps("target"), steps("fixed")
print(f"shear steps: target-error stop {t:.0f}, fixed strain {f:.0f}; saving {100 * (1 - t / f):.0f} %")
PY
