#!/bin/bash
# One rheodem run that survives its wall-time limit, preemption and node failure.
#
#   sbatch cluster/checkpointed_job.sbatch CONFIG [more rheodem run arguments]
#
# - SLURM sends SIGUSR1 to this batch shell 300 s before the time limit (--signal=B:USR1@300;
#   B: = the batch shell only, so the signal reaches the ranks once, through mpirun, which
#   forwards SIGUSR1 to every rank). The ranks finish their step, agree, write a checkpoint
#   beside the output and exit with code 3; this script then requeues the job.
# - Every start runs with --resume: the newest valid checkpoint beside the output is
#   continued (none: a fresh start), so a requeued, preempted or crashed job carries on.
# - 300 s leaves room for the checkpoint write of large runs (docs/checkpoints.md: well
#   under a second for 262144 particles on a local disk; allow for a slow shared filesystem).
# - Set checkpoint.interval_minutes in the config as well: a node failure gives no signal.
#
# Exit codes (app/main.cpp): 0 done, 1 run-time error, 2 bad input, 3 checkpointed on a
# signal (requeued here), 4 invariant violated (NaN, exploding velocity; not requeued).
#
# To add this to other job scripts (e.g. the sweep scripts in cluster/): copy the three
# #SBATCH lines --signal, --requeue, --open-mode, run rheodem with --resume in the background
# under `trap forward USR1 TERM`, and requeue on exit code 3 as below.
#SBATCH --job-name=rheodem
#SBATCH --ntasks=4
#SBATCH --time=24:00:00
#SBATCH --signal=B:USR1@300
#SBATCH --requeue
#SBATCH --open-mode=append
#SBATCH --output=rheodem-%x-%j.log
set -u
CONFIG=${1:?usage: sbatch checkpointed_job.sbatch CONFIG [rheodem run arguments]}
shift
RHEODEM=${RHEODEM:-build/rheodem}
NTASKS=${SLURM_NTASKS:-1}

mpirun -np "$NTASKS" "$RHEODEM" run "$CONFIG" --resume "$@" &
launcher=$!
forward() { kill -USR1 "$launcher" 2>/dev/null; }
trap forward USR1 TERM INT
# `wait` returns early when a trapped signal arrives: wait until the launcher has really ended.
rc=0
while true; do
  wait "$launcher"; rc=$?
  kill -0 "$launcher" 2>/dev/null || break
done
echo "rheodem exit code $rc"
if [ "$rc" -eq 3 ] && [ -n "${SLURM_JOB_ID:-}" ]; then
  echo "checkpoint written; requeueing job $SLURM_JOB_ID"
  scontrol requeue "$SLURM_JOB_ID"
fi
exit "$rc"
