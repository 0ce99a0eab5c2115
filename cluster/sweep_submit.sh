#!/usr/bin/env bash
# Submits the unfinished points of a sweep as one SLURM job array (cluster/sweep_slurm.sbatch),
# plus a collect job that runs after the array and writes the table:
#   bash cluster/sweep_submit.sh SWEEP.toml [--out-dir DIR] [--table TABLE.h5] [sbatch options...]
# e.g. bash cluster/sweep_submit.sh cases/simple_shear/sweep_paper.toml --ntasks=4 --cpus-per-task=4
# The collect job writes TABLE.h5 and TABLE.csv (default: OUT_DIR/table.h5) and lists missing
# or failed points in its output. Prints the array job id. Environment: RHEODEM (build/rheodem).
set -euo pipefail
[ $# -ge 1 ] || { echo "usage: $0 SWEEP.toml [--out-dir DIR] [--table TABLE.h5] [sbatch options...]" >&2; exit 2; }
sweep=$1; shift
outdir=(); table=""; sbatch_opts=()
while [ $# -gt 0 ]; do
  case "$1" in
    --out-dir) outdir=(--out-dir "${2:?}"); shift 2 ;;
    --table) table=${2:?}; shift 2 ;;
    *) sbatch_opts+=("$1"); shift ;;
  esac
done
export RHEODEM=${RHEODEM:-build/rheodem}
here=$(cd "$(dirname "$0")" && pwd)
indices=$("$RHEODEM" sweep plan "$sweep" "${outdir[@]}" --pending --tsv | cut -f 1 | paste -sd, -)
if [ -z "$indices" ]; then echo "all points of $sweep are finished"; exit 0; fi
if [ -z "$table" ]; then
  dir=${outdir[1]:-$("$RHEODEM" sweep plan "$sweep" | sed -n 's/.*run files in //p' | head -n 1)}
  table=$dir/table.h5
fi
mkdir -p "$(dirname "$table")"
job=$(sbatch --parsable --array="$indices" "${sbatch_opts[@]}" "$here/sweep_slurm.sbatch" "$sweep" "${outdir[@]}")
job=${job%%;*}
echo "submitted array job $job: points $indices"
sbatch --parsable --job-name=rheodem-collect --dependency=afterany:"$job" --ntasks=1 --cpus-per-task=1 \
  --time=00:30:00 --output="${table%.h5}.collect.out" \
  --wrap="$RHEODEM sweep collect $sweep ${outdir[*]} -o $table --csv ${table%.h5}.csv" > /dev/null
echo "collect job after it: $table, ${table%.h5}.csv"
echo "$job" > "${table%.h5}.jobid"
