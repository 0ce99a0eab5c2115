#!/usr/bin/env bash
# One point of a sweep per SLURM array task. Submit with cluster/sweep_submit.sh, or directly:
#   sbatch --array=0-$((N-1)) [options] cluster/sweep_slurm.sbatch SWEEP.toml [--out-dir DIR]
# Each task runs point $SLURM_ARRAY_TASK_ID (rheodem sweep plan --point) on --ntasks MPI ranks
# with --cpus-per-task OpenMP threads each; a point that is already finished (or whose row the
# sweep's table holds) is skipped, so a resubmitted array resumes; an interrupted point continues
# from its newest checkpoint (--resume), and a finished one records its row in the table. Override any default on the sbatch command line, e.g.
#   sbatch --ntasks=4 --cpus-per-task=8 --time=48:00:00 --partition=long ...
# Environment: RHEODEM (default build/rheodem, relative to the submit directory), LAUNCHER
# (default "mpirun -np $SLURM_NTASKS --map-by slot:PE=$OMP_NUM_THREADS --bind-to core"; where the
# site's srun starts Open MPI through PMIx: LAUNCHER="srun --mpi=pmix"). With Debian's packages
# on one node, srun --mpi=pmix started 1-rank runs but a 2-rank run hung in start-up, while
# mpirun ran 1 and 2 ranks (tests/test_sweep_slurm.sh, docs/sweeps.md).
#SBATCH --job-name=rheodem-sweep
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1
#SBATCH --mem-per-cpu=2G
#SBATCH --time=24:00:00
#SBATCH --output=slurm-%A_%a.out
set -euo pipefail
[ $# -ge 1 ] || { echo "usage: sbatch --array=... $0 SWEEP.toml [--out-dir DIR]" >&2; exit 2; }
sweep=$1; shift
: "${SLURM_ARRAY_TASK_ID:?run this script as a SLURM array job (sbatch --array=...)}"
rheodem=${RHEODEM:-build/rheodem}
export OMP_NUM_THREADS=${SLURM_CPUS_PER_TASK:-1}
export OMP_PROC_BIND=${OMP_PROC_BIND:-close} OMP_PLACES=${OMP_PLACES:-cores}
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
# Open MPI's mpirun reads the allocation from SLURM; each rank gets its --cpus-per-task cores.
launcher=${LAUNCHER:-mpirun -np ${SLURM_NTASKS:-1} --map-by slot:PE=${OMP_NUM_THREADS} --bind-to core}

line=$("$rheodem" sweep plan "$sweep" "$@" --point "$SLURM_ARRAY_TASK_ID" --pending --tsv --exe "$launcher $rheodem")
if [ -z "$line" ]; then echo "point $SLURM_ARRAY_TASK_ID is finished already"; exit 0; fi
IFS=$'\t' read -r index name file marker cmd <<< "$line"
mkdir -p "$(dirname "$file")"
rm -f "$marker"
echo "task $SLURM_ARRAY_TASK_ID: point $name on ${SLURM_NTASKS:-1} rank(s) x $OMP_NUM_THREADS thread(s), node $(hostname)"
echo "$cmd"
rc=0
eval "$cmd" > "${file%.h5}.log" 2>&1 || rc=$?
if [ $rc -ne 0 ]; then echo $rc > "$marker"; echo "FAILED $name (exit $rc, see ${file%.h5}.log)"; exit $rc; fi
# The finished point's row goes into the sweep's table (if it has one), under a lock.
"$rheodem" sweep record "$sweep" "$@" --point "$SLURM_ARRAY_TASK_ID"
tail -n 8 "${file%.h5}.log"
