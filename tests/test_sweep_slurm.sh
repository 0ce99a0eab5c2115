#!/usr/bin/env bash
# End-to-end SLURM test: starts a single-node SLURM on this machine (tests/slurm_local.sh:
# munged, slurmctld and slurmd with a generated slurm.conf under a temporary directory),
# submits the 4-point tiny sweep as a job array with cluster/sweep_submit.sh, waits, and checks
# the collected table. Stops the daemons at the end.
#   tests/test_sweep_slurm.sh RHEODEM SOURCE_DIR
# Exit 77 (ctest: skipped) only when the SLURM or munge binaries are missing; cluster/setup.sh
# installs them (Debian slurm-wlm, munge), so CI always runs this test.
set -euo pipefail
rheodem=$(realpath "$1"); cd "$2"
source tests/slurm_local.sh
slurm_local_require
T=$(mktemp -d /tmp/rheodem_slurm.XXXXXX); chmod 700 "$T"
cleanup() {
  slurm_local_stop
  [ "${KEEP:-0}" = 1 ] || rm -rf "$T"
}
trap cleanup EXIT
fail() {
  echo "FAIL: $*" >&2
  { slurm_local_logs; for f in "$T"/out/*.out "$T"/out/*.log; do [ -f "$f" ] && { echo "== $f"; tail -n 20 "$f"; }; done; } >&2
  exit 1
}
mkdir -p "$T/out"
slurm_local_start "$T" || fail "SLURM start"

export RHEODEM=$rheodem OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
bash cluster/sweep_submit.sh tests/sweep_tiny.toml --out-dir "$T/out" --table "$T/out/table.h5" \
  --output="$T/out/slurm-%A_%a.out" --time=00:10:00 --mem-per-cpu=500M --ntasks=2 | tee "$T/submit.txt"
job=$(cat "$T/out/table.jobid")
for i in $(seq 240); do
  [ -z "$(squeue -h 2> /dev/null)" ] && [ -f "$T/out/table.csv" ] && break
  sleep 0.5
done
[ -f "$T/out/table.csv" ] || fail "no table after 120 s (jobs left: $(squeue -h | wc -l))"
echo "array job $job done"; cat "$T/out/table.collect.out"
# every task ran exactly its own point, on 2 MPI ranks (--ntasks=2: a domain decomposition)
for k in 0 1 2 3; do
  grep -q "^task $k: point .* on 2 rank(s)" "$T/out/slurm-${job}_$k.out" || fail "task $k did not run its point on 2 ranks"
done
[ "$(grep -l 'domain decomposition: 2 x 1 x 1' "$T"/out/w2_*.log | wc -l)" = 4 ] || fail "not every point ran on 2 ranks"
[ "$(tail -n +2 "$T/out/table.csv" | wc -l)" = 4 ] || fail "the table should have 4 rows"
grep -q "missing\|failed" "$T/out/table.collect.out" && fail "collect reports missing or failed points"
# physical sanity of every row: the steady state of a dense sheared packing
awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) c[$i] = i; next }
         { I = $c["I"]; mu = $c["mu"]; phi = $c["phi"]; C = $c["C"];
           if (!(I > 0.05 && I < 0.5 && mu > 0.1 && mu < 0.6 && phi > 0.6 && phi < 0.8 && C > 3 && C < 9)) {
             print "bad row: " $0; bad = 1 } }
         END { exit bad }' "$T/out/table.csv" || fail "unphysical values in the table"
"$rheodem" sweep collect tests/sweep_tiny.toml --out-dir "$T/out" -o "$T/check.h5" --require-complete > /dev/null \
  || fail "collect --require-complete reports missing points"
echo "PASS: 4-point sweep as SLURM array job $job, table of 4 rows"
