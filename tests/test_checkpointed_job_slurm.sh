#!/usr/bin/env bash
# cluster/checkpointed_job.sbatch through a real single-node SLURM (tests/slurm_local.sh): a
# 2-rank simple-shear job is signalled the way SLURM signals it before its time limit
# (--signal=B:USR1: SIGUSR1 to the batch shell only, here sent at once with
# `scancel --signal=USR1 --batch`), writes a checkpoint, exits with code 3 and requeues itself;
# SLURM starts it again, it resumes from the checkpoint and finishes. Its final state must equal
# that of an uninterrupted run of the same config (same ranks and threads) bitwise.
#   tests/test_checkpointed_job_slurm.sh RHEODEM SOURCE_DIR
# SIGNAL=time_limit (not in ctest, ~2.5 min): SLURM sends the signal itself, from a real time
# limit (--time=1 --signal=B:USR1@45; slurmctld checks every 30 s, so it comes 15-45 s into each
# start), on a longer run (strain 500: 1.55e6 steps; 200 strain took 26.5 s in one run
# under SLURM on the idle 2-core VM, and 2-4x longer in another) that is requeued once or more
# before it finishes; it fails if the run ends before the first signal (a machine much faster
# than that) or has not finished 180 s after a requeue (much slower). Speed-sensitive: rerun
# it where it fails before reading anything into it.
# Exit 77 (ctest: skipped) only when the SLURM or munge binaries are missing or we are not root.
set -euo pipefail
rheodem=$(realpath "$1"); cd "$2"
source tests/slurm_local.sh
slurm_local_require scancel mpirun
T=$(mktemp -d /tmp/rheodem_slurm_ckpt.XXXXXX); chmod 700 "$T"
ref_pid=""
cleanup() {
  if [ -n "$ref_pid" ]; then kill "$ref_pid" 2> /dev/null; wait "$ref_pid" 2> /dev/null || true; fi
  slurm_local_stop
  [ "${KEEP:-0}" = 1 ] || rm -rf "$T"
}
mode=${SIGNAL:-scancel}
case "$mode" in
  # ~3 s of shear on an idle machine: time to signal it. RHEODEM_TEST_SHEAR_STRAIN (set under the
  # thread sanitizer, 40x slower: strain 75 did not finish within the 180 s after the requeue).
  scancel) strain=${RHEODEM_TEST_SHEAR_STRAIN:-75.0} limit=(--time=00:10:00) ;;
  time_limit) strain=500.0 limit=(--time=1 --signal=B:USR1@45) ;;
  *) echo "SIGNAL must be scancel or time_limit, not '$mode'" >&2; exit 2 ;;
esac
trap cleanup EXIT
fail() {
  echo "FAIL: $*" >&2
  { slurm_local_logs; scontrol -o show job "${job:-0}" 2> /dev/null
    for f in "$T"/job.log "$T"/ref/ref.log; do [ -f "$f" ] && { echo "== $f"; tail -n 30 "$f"; }; done; } >&2
  exit 1
}
# Requeued jobs wait 5 s (instead of 120) before they may start again.
slurm_local_start "$T" --requeue-delay 5 || fail "SLURM start"

# A tiny scene: 256 spheres, a few seconds of shear on 2 ranks (strain 75). Not quiet, so the log shows
# when the shear has begun. interval_steps: no periodic checkpoint falls inside this run, but
# both runs write a final one, the state compared below.
source tests/tiny_shear_scene.sh
write_config() {  # write_config OUTPUT_FILE
  tiny_shear_scene 256 0.1 "$strain" "$1" "snapshot_strain = 0.0" $'[checkpoint]\ninterval_steps = 100000000'
}
mkdir -p "$T/ref"
write_config "$T/job.h5" > "$T/job.toml"
write_config "$T/ref/job.h5" > "$T/ref/job.toml"

export RHEODEM=$rheodem OMP_NUM_THREADS=1 OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
# scancel: --time=10 min, so SLURM's own signal (300 s before the limit) would come after
# 5 min, long after this test; the signal below stands in for it.
job=$(sbatch --parsable --ntasks=2 "${limit[@]}" --mem-per-cpu=500M --output="$T/job.log" \
  cluster/checkpointed_job.sbatch "$T/job.toml")
job=${job%%;*}
echo "submitted job $job"

job_field() {  # job_field NAME: the field NAME=... of `scontrol show job`
  scontrol -o show job "$job" 2> /dev/null | tr ' ' '\n' | sed -n "s/^$1=//p"
}
# Signal once the shear phase has begun (its first progress line; the preparation before it
# takes no checkpoint), so the checkpoint falls in the middle of the shear.
for i in $(seq 120); do
  [ "$(job_field JobState)" = RUNNING ] && grep -q "^shear: step" "$T/job.log" 2> /dev/null && break
  sleep 0.5
done
grep -q "^shear: step" "$T/job.log" 2> /dev/null || fail "the job did not start shearing within 60 s"
[ -e "$T/job.h5" ] || fail "the job is shearing but wrote no output file"
if [ "$mode" = scancel ]; then
  scancel --signal=USR1 --batch "$job" || fail "scancel --signal=USR1 --batch $job"
  echo "sent SIGUSR1 to the batch shell of job $job"
fi

for i in $(seq 120); do grep -q "^checkpoint written; requeueing" "$T/job.log" && break; sleep 0.5; done
grep -q "^rheodem exit code 3$" "$T/job.log" || fail "the signalled run did not exit with code 3 (SIGNAL=time_limit: did the run end before SLURM signalled it?)"
grep -q "^checkpoint written; requeueing job $job$" "$T/job.log" || fail "the job did not requeue itself"
ckpt=$(sed -n 's/^rheodem: SIGUSR1 received: checkpoint \([^ ]*\) written.*/\1/p' "$T/job.log" | head -n 1)
[ -n "$ckpt" ] && [ -f "$ckpt" ] || fail "no checkpoint beside the output after the signal"
echo "exit code 3, checkpoint $(basename "$ckpt"), the job requeues itself"

# The uninterrupted reference run, outside SLURM, while the job waits to start again.
mpirun -np 2 --oversubscribe "$rheodem" run "$T/ref/job.toml" > "$T/ref/ref.log" 2>&1 &
ref_pid=$!

for i in $(seq 360); do
  case "$(job_field JobState)" in COMPLETED | FAILED | CANCELLED | TIMEOUT | NODE_FAIL | OUT_OF_MEMORY) break ;; esac
  sleep 0.5
done
state=$(job_field JobState)
[ "$state" = COMPLETED ] || fail "the job did not complete after its requeue (state $state after up to 180 s, restarts $(job_field Restarts))"
restarts=$(job_field Restarts)
[ "$mode" = scancel ] && [ "$restarts" != 1 ] && fail "expected 1 restart of the job, SLURM says $restarts"
[ "$restarts" -ge 1 ] || fail "SLURM did not restart the job (Restarts=$restarts)"
[ "$(job_field ExitCode)" = 0:0 ] || fail "the resumed job's exit code is $(job_field ExitCode)"
grep -q "^restart from $ckpt" "$T/job.log" || fail "the requeued job did not resume from $ckpt"
grep -q "^rheodem exit code 0$" "$T/job.log" || fail "the resumed run did not exit with code 0"
grep -q "^steady state" "$T/job.log" || fail "the resumed run printed no steady-state summary"
echo "job $job requeued $restarts time(s), resumed from its checkpoint(s) and completed"

wait "$ref_pid" || fail "the reference run failed"
ref_pid=""
# The checkpoint was taken inside the shear phase, not at its ends; the final state (the final
# checkpoint), the time series and the /steady averages equal the uninterrupted run's bitwise.
/usr/bin/python3 - "$T/job.h5" "$T/ref/job.h5" "$ckpt" <<'PY' || fail "resumed and uninterrupted runs differ"
import glob, re, sys
import h5py, numpy as np
run, ref, ckpt = sys.argv[1:]
def step(f): return int(re.search(r"\.ckpt\.(\d+)\.h5$", f).group(1))
def final(out): return max(glob.glob(out[:-3] + ".ckpt.*.h5"), key=step)
bad = []
with h5py.File(run) as a, h5py.File(ref) as b:
    sa, sb = a["steady"].attrs, b["steady"].attrs
    start, end = int(sb["preparation_steps"]), int(sb["preparation_steps"] + sb["shear_steps"])
    if not start < step(ckpt) < end:
        bad.append(f"checkpoint step {step(ckpt)} not inside the shear phase (steps {start}..{end})")
    timing = {"preparation_seconds", "shear_seconds", "peak_memory_bytes_all_ranks"}
    keys = set(sa) | set(sb)
    bad += [f"/steady {k}: {sa.get(k)} vs {sb.get(k)}" for k in sorted(keys - timing)
            if k not in sa or k not in sb or np.asarray(sa[k]).tobytes() != np.asarray(sb[k]).tobytes()]
    series = set(a["time_series"]) | set(b["time_series"])
    bad += [f"/time_series/{k}" for k in sorted(series)
            if k not in a["time_series"] or k not in b["time_series"]
            or a["time_series"][k][()].tobytes() != b["time_series"][k][()].tobytes()]
    print(f"/steady: reached {int(sa['reached'])}, mu {sa['mu']:.6g}, phi {sa['phi']:.6g}, "
          f"{len(a['time_series/step'])} time-series rows")
fa, fb = final(run), final(ref)
with h5py.File(fa) as a, h5py.File(fb) as b:
    names = []
    a.visititems(lambda n, o: names.append(n) if isinstance(o, h5py.Dataset) else None)
    names_b = []
    b.visititems(lambda n, o: names_b.append(n) if isinstance(o, h5py.Dataset) else None)
    if sorted(names) != sorted(names_b): bad.append(f"checkpoint datasets {names} vs {names_b}")
    bad += [f"final checkpoint {n}" for n in names if n in b and a[n][()].tobytes() != b[n][()].tobytes()]
    bad += [f"final checkpoint attribute {k}" for k in ("step", "time", "particles", "histories", "ranks", "threads")
            if np.asarray(a.attrs[k]).tobytes() != np.asarray(b.attrs[k]).tobytes()]
    print(f"final checkpoints {fa.split('/')[-1]}: {len(names)} datasets compared, "
          f"checkpoint at step {step(ckpt)} of shear steps {start}..{end}")
for m in bad: print("differs:", m)
sys.exit(1 if bad else 0)
PY
echo "PASS: job $job signalled at $(basename "$ckpt"), requeued by SLURM, resumed and finished bitwise equal to the uninterrupted run"
