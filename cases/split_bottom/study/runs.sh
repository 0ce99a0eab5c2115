#!/usr/bin/env bash
# The Table-1 split-bottom cell (cases/split_bottom/default.toml, 30 degree wedge) across Omega:
# Omega = 0.01, 0.03, 0.1, 0.3, 0.75 rev/s at g = 9.81 m/s^2, a second gravity (4 g = 39.24) at
# 0.03 and 0.3 rev/s for p* > 0.01, and a second seed at 0.1 rev/s for the run-to-run scatter.
#
#   bash cases/split_bottom/study/runs.sh list              # name and command of every run
#   bash cases/split_bottom/study/runs.sh plan              # steps and core-hours per run
#   bash cases/split_bottom/study/runs.sh run [NAME...]     # run the unfinished ones, one at a time
#   bash cases/split_bottom/study/runs.sh index K           # run the K-th (0-based; SLURM arrays)
#   sbatch --array=0-7 --ntasks=2 --time=24:00:00 --signal=B:USR1@300 \
#       --wrap 'bash cases/split_bottom/study/runs.sh index $SLURM_ARRAY_TASK_ID'
#
# Length of each run, in revolutions, so that every Omega sees the same strain: the band is
# steady after about 0.02 revolutions (docs/split_bottom.md: 0.2 s at 0.1 rev/s), so averaging
# starts at 0.05 revolutions; the averaging window is 0.4 revolutions. The band-centre shear rate
# from an erf band omega = Omega/2 (1 + erf((r - R_c)/W)) is r d(omega)/dr = R_c Omega/(sqrt(pi) W)
# at r = R_c: 15 Omega[rev/s] per second for the default scene's surface band (R_c = 70.6 mm,
# W = 16.5 mm; narrower, so faster, below), so 0.4 revolutions accumulate a strain of about 6
# at the surface and more below. tools/split_bottom_bands_table.py measures it per height in the finished runs
# (strain_in_window = band-centre CG strain rate x window length) and marks rows below 3.
# Finished: the run file holds the /split_bottom group (written at the end). Every run has
# checkpoints every 30 minutes and restarts with --resume, so an interrupted run continues.
set -euo pipefail
RHEODEM=${RHEODEM:-build/rheodem}
OUT=${OUT:-sweeps/split_bottom_study}
CONFIG=cases/split_bottom/default.toml
START_REV=0.05
WINDOW_REV=0.4
# name omega_rev_s gravity seed
RUNS=(
  "O0.01_g9.81 0.01 9.81 1"
  "O0.03_g9.81 0.03 9.81 1"
  "O0.1_g9.81 0.1 9.81 1"
  "O0.3_g9.81 0.3 9.81 1"
  "O0.75_g9.81 0.75 9.81 1"
  "O0.03_g39.24 0.03 39.24 1"
  "O0.3_g39.24 0.3 39.24 1"
  "O0.1_g9.81_seed2 0.1 9.81 2"
)

command_of() {  # NAME OMEGA GRAVITY SEED
  local start window
  start=$(awk -v r="$START_REV" -v o="$2" 'BEGIN { printf "%.6g", r / o }')
  window=$(awk -v r="$WINDOW_REV" -v o="$2" 'BEGIN { printf "%.6g", r / o }')
  echo "$RHEODEM run $CONFIG --set drive.revolutions_per_second=$2 --set gravity.magnitude=$3 --set scene.seed=$4" \
       "--set measure.start_time=$start --set run.time=$(awk -v s="$start" -v w="$window" 'BEGIN { printf "%.6g", s + w }')" \
       "--set checkpoint.interval_minutes=30 --set output.quiet=true -o $OUT/$1.h5 --resume"
}

finished() { /usr/bin/python3 -c "import sys, h5py; sys.exit(0 if 'samples' in h5py.File(sys.argv[1], 'r')['split_bottom'].attrs else 1)" "$1" 2> /dev/null; }

run_one() {  # LINE
  read -r name omega gravity seed <<< "$1"
  if finished "$OUT/$name.h5"; then echo "$name: finished"; return; fi
  mkdir -p "$OUT"
  echo "$name: running"
  $(command_of "$name" "$omega" "$gravity" "$seed") > "$OUT/$name.log" 2>&1
}

case "${1:-}" in
  list) for line in "${RUNS[@]}"; do read -r n o g s <<< "$line"; echo "$n: $(command_of "$n" "$o" "$g" "$s")"; done ;;
  plan)
    # Steps: filling (37,335 steps measured for this scene, docs/split_bottom.md) + rotation at
    # the scene's dt; cost at 3.4e6 particle-steps per core-second (measured, 1 rank, same doc).
    total=0
    for line in "${RUNS[@]}"; do
      read -r n o g s <<< "$line"
      info=$($(command_of "$n" "$o" "$g" "$s" | sed 's/ run / check /; s/ -o .*//'))
      dt=$(echo "$info" | awk '/^time step dt =/ {print $5; exit}')
      N=$(echo "$info" | awk -F'N = ' '/^scene split_bottom/ {split($2, a, ","); print a[1]; exit}')
      line_cost=$(awk -v o="$o" -v dt="$dt" -v N="$N" -v a="$START_REV" -v w="$WINDOW_REV" 'BEGIN {
        steps = 37335 + (a + w) / o / dt; ch = 1.1 * N * steps / 3.4e6 / 3600;  # 1.1: wall particles
        printf "%.3g rotation s, %.3g steps, %.3g core-hours", (a + w) / o, steps, ch }')
      echo "$n: N = $N grains, dt = $dt s, $line_cost"
      total=$(awk -v t="$total" -v c="$(echo "$line_cost" | awk '{print $(NF-1)}')" 'BEGIN { print t + c }')
    done
    echo "total: $total core-hours" ;;
  run) shift; for line in "${RUNS[@]}"; do
         read -r n _ <<< "$line"
         if [ $# -eq 0 ] || [[ " $* " == *" $n "* ]]; then run_one "$line"; fi
       done ;;
  index) run_one "${RUNS[${2:?index}]}" ;;
  *) sed -n '2,11p' "$0"; exit 2 ;;
esac
