# A single-node SLURM of our own for the tests that submit real jobs (sourced, not run):
# munged, slurmctld and slurmd with a generated slurm.conf, all under one temporary directory,
# as root without systemd; nothing system-wide is touched.
#   source tests/slurm_local.sh
#   slurm_local_require scancel ...          # exit 77 (ctest: skipped) without the binaries or root
#   slurm_local_start DIR [--requeue-delay S] # start the daemons, export SLURM_CONF, wait until idle
#   slurm_local_logs                          # tails of the daemon logs, for a failure report
#   slurm_local_stop                          # cancel what is left of the jobs, stop the daemons
# cluster/setup.sh installs the binaries (Debian slurm-wlm, munge), so CI always runs these tests.

slurm_local_pids=()
slurm_local_dir=""

# Exits 77 unless munge, the SLURM daemons and commands (and any extra commands named) are
# installed and we are root (slurmd must run as root).
slurm_local_require() {
  local b
  for b in munged mungekey slurmctld slurmd sbatch squeue sinfo scontrol "$@"; do
    command -v "$b" > /dev/null || { echo "SKIP: '$b' not found; install Debian slurm-wlm and munge (bash cluster/setup.sh does)"; exit 77; }
  done
  [ "$(id -u)" = 0 ] || { echo "SKIP: the single-node SLURM test starts slurmd and must run as root"; exit 77; }
}

# slurm_local_start DIR [--requeue-delay SECONDS]
# --requeue-delay: how long a requeued job waits before it may start again. SLURM ties this to
# the job credential lifetime (AuthInfo cred_expire, default 120 s); the main scheduling loop
# then runs every second, so a requeued job restarts within about SECONDS + 1 s instead of the
# default 120 + up to 60 s.
slurm_local_start() {
  local T=$1; shift
  local cred_expire=120 sched=""
  while [ $# -gt 0 ]; do
    case "$1" in
      --requeue-delay) cred_expire=${2:?}; sched="SchedulerParameters=sched_interval=1,bf_interval=1"; shift 2 ;;
      *) echo "slurm_local_start: unknown option '$1'" >&2; return 2 ;;
    esac
  done
  slurm_local_dir=$T
  mkdir -p "$T/state" "$T/spool"
  # munge: a fresh key and socket of our own.
  mungekey --create --keyfile="$T/munge.key" 2> /dev/null || dd if=/dev/urandom of="$T/munge.key" bs=1024 count=1 2> /dev/null
  chmod 600 "$T/munge.key"
  munged --foreground --force --socket="$T/munge.socket" --key-file="$T/munge.key" --pid-file="$T/munged.pid" \
    --log-file="$T/munged.log" --seed-file="$T/munged.seed" > "$T/munged.stdout.log" 2>&1 &
  slurm_local_pids+=($!)

  local host port cpus mem
  host=$(hostname -s)
  port=$((20000 + $$ % 20000))
  # At least 2 CPUs for 2-rank jobs (config_overrides lets a 1-core machine claim 2); not
  # nproc, which follows OMP_NUM_THREADS.
  cpus=$(getconf _NPROCESSORS_ONLN); [ "$cpus" -ge 2 ] || cpus=2
  mem=$(awk '/MemTotal/ {print int($2 / 1024 * 0.9)}' /proc/meminfo)
  cat > "$T/slurm.conf" <<CONF
ClusterName=rheodemtest
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$port
SlurmdPort=$((port + 1))
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$T/munge.socket,cred_expire=$cred_expire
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
$sched
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SlurmdParameters=config_overrides
ReturnToService=2
JobRequeue=1
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=test Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
  export SLURM_CONF=$T/slurm.conf
  slurmctld -D -c -f "$SLURM_CONF" > "$T/slurmctld.stdout.log" 2>&1 &
  slurm_local_pids+=($!)
  slurmd -D -f "$SLURM_CONF" > "$T/slurmd.stdout.log" 2>&1 &
  slurm_local_pids+=($!)
  local state="" i
  for i in $(seq 60); do
    state=$(sinfo -h -N -o %T 2> /dev/null | head -n 1 || true)
    [ "$state" = idle ] && break
    sleep 0.5
  done
  [ "$state" = idle ] || { echo "the single-node SLURM did not come up (node state '$state')" >&2; return 1; }
  echo "SLURM up: node $host idle, port $port"
}

slurm_local_logs() {
  local f
  for f in "$slurm_local_dir"/*.log; do [ -f "$f" ] && { echo "== $f"; tail -n 20 "$f"; }; done
}

slurm_local_stop() {
  # Cancel what is left of the test's jobs first, so no job step outlives the daemons.
  if [ -n "${SLURM_CONF:-}" ] && [ -n "$(squeue -h 2> /dev/null)" ]; then
    scancel --user="$(id -un)" 2> /dev/null || true
    local i
    for i in $(seq 20); do [ -z "$(squeue -h 2> /dev/null)" ] && break; sleep 0.5; done
  fi
  local p
  for p in "${slurm_local_pids[@]}"; do kill "$p" 2> /dev/null || true; done
  for p in "${slurm_local_pids[@]}"; do wait "$p" 2> /dev/null || true; done
  slurm_local_pids=()
}
