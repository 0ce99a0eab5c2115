#!/usr/bin/env bash
# End-to-end SLURM test: starts a single-node SLURM on this machine (munged, slurmctld and
# slurmd with a generated slurm.conf, all under a temporary directory, as root without
# systemd), submits the 4-point tiny sweep as a job array with cluster/sweep_submit.sh, waits,
# and checks the collected table. Stops the daemons at the end.
#   tests/test_sweep_slurm.sh RHEODEM SOURCE_DIR
# Exit 77 (ctest: skipped) only when the SLURM or munge binaries are missing; cluster/setup.sh
# installs them (Debian slurm-wlm, munge), so CI always runs this test.
set -euo pipefail
rheodem=$(realpath "$1"); cd "$2"
for b in munged mungekey slurmctld slurmd sbatch squeue sinfo scontrol; do
  command -v "$b" > /dev/null || { echo "SKIP: '$b' not found; install Debian slurm-wlm and munge (bash cluster/setup.sh does)"; exit 77; }
done
[ "$(id -u)" = 0 ] || { echo "SKIP: the single-node SLURM test starts slurmd and must run as root"; exit 77; }
T=$(mktemp -d /tmp/rheodem_slurm.XXXXXX); chmod 700 "$T"
pids=()
cleanup() {
  # Cancel what is left of the test's jobs first, so no job step outlives the daemons.
  if [ -n "${SLURM_CONF:-}" ] && [ -n "$(squeue -h 2> /dev/null)" ]; then
    scancel --user="$(id -un)" 2> /dev/null || true
    for i in $(seq 20); do [ -z "$(squeue -h 2> /dev/null)" ] && break; sleep 0.5; done
  fi
  for p in "${pids[@]}"; do kill "$p" 2> /dev/null || true; done
  for p in "${pids[@]}"; do wait "$p" 2> /dev/null || true; done
  [ "${KEEP:-0}" = 1 ] || rm -rf "$T"
}
trap cleanup EXIT
fail() {
  echo "FAIL: $*" >&2
  for f in "$T"/*.log "$T"/out/*.out "$T"/out/*.log; do [ -f "$f" ] && { echo "== $f"; tail -n 20 "$f"; }; done >&2
  exit 1
}

# munge: a fresh key and socket of our own, so nothing system-wide is touched.
mungekey --create --keyfile="$T/munge.key" 2> /dev/null || dd if=/dev/urandom of="$T/munge.key" bs=1024 count=1 2> /dev/null
chmod 600 "$T/munge.key"
munged --foreground --force --socket="$T/munge.socket" --key-file="$T/munge.key" --pid-file="$T/munged.pid" \
  --log-file="$T/munged.log" --seed-file="$T/munged.seed" > "$T/munged.stdout.log" 2>&1 &
pids+=($!)

host=$(hostname -s)
port=$((20000 + $$ % 20000))
# At least 2 CPUs for the 2-rank points (config_overrides lets a 1-core machine claim 2); not
# nproc, which follows OMP_NUM_THREADS.
cpus=$(getconf _NPROCESSORS_ONLN); [ "$cpus" -ge 2 ] || cpus=2
mem=$(awk '/MemTotal/ {print int($2 / 1024 * 0.9)}' /proc/meminfo)
mkdir -p "$T/state" "$T/spool" "$T/out"
cat > "$T/slurm.conf" <<CONF
ClusterName=rheodemtest
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$port
SlurmdPort=$((port + 1))
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$T/munge.socket
StateSaveLocation=$T/state
SlurmdSpoolDir=$T/spool
SlurmctldPidFile=$T/slurmctld.pid
SlurmdPidFile=$T/slurmd.pid
SlurmctldLogFile=$T/slurmctld.log
SlurmdLogFile=$T/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SwitchType=switch/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SlurmdParameters=config_overrides
ReturnToService=2
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=test Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF=$T/slurm.conf
slurmctld -D -c -f "$SLURM_CONF" > "$T/slurmctld.stdout.log" 2>&1 &
pids+=($!)
slurmd -D -f "$SLURM_CONF" > "$T/slurmd.stdout.log" 2>&1 &
pids+=($!)
for i in $(seq 60); do
  state=$(sinfo -h -N -o %T 2> /dev/null | head -n 1 || true)
  [ "$state" = idle ] && break
  sleep 0.5
done
[ "$state" = idle ] || fail "the single-node SLURM did not come up (node state '$state')"
echo "SLURM up: node $host idle, port $port"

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
