#!/usr/bin/env bash
# Local sweep runner: runs the points of a sweep that are not finished yet, one after another
# (or JOBS at a time), so an interrupted sweep resumes where it stopped.
#   bash cluster/sweep_local.sh SWEEP.toml [-j JOBS] [--max K] [--out-dir DIR] [--table T.csv]
#     -j JOBS      runs at a time (default 1); each run uses OMP_NUM_THREADS threads (default 1)
#     --max K      run at most K of the pending points (e.g. to split a sweep over sessions)
#     --out-dir    directory of the run files (default: the sweep's output_dir)
#     --table      the table of finished rows (default: the sweep's sweep.table, if any)
# A point whose row the table holds is skipped (it finished on another machine); a point that
# finishes here has its row recorded in the table (rheodem sweep record), so committing the
# small table carries the sweep across machines. An interrupted point resumes from its newest
# checkpoint beside its run file (the commands carry --resume).
# Environment: RHEODEM (default build/rheodem). A finished point has /steady in its run file
# (rheodem sweep status); a failed run leaves NAME.failed (its exit code) and NAME.log.
set -euo pipefail
usage() { echo "usage: $0 SWEEP.toml [-j JOBS] [--max K] [--out-dir DIR] [--table T.csv]" >&2; exit 2; }
[ $# -ge 1 ] || usage
sweep=$1; shift
jobs=1; max=0; outdir=()
while [ $# -gt 0 ]; do
  case "$1" in
    -j) jobs=${2:?}; shift 2 ;;
    --max) max=${2:?}; shift 2 ;;
    --out-dir) outdir+=(--out-dir "${2:?}"); shift 2 ;;
    --table) outdir+=(--table "${2:?}"); shift 2 ;;
    *) usage ;;
  esac
done
[[ "$jobs" =~ ^[1-9][0-9]*$ ]] || { echo "$0: -j must be a positive integer, got '$jobs'" >&2; exit 2; }
[[ "$max" =~ ^[0-9]+$ ]] || { echo "$0: --max must be a non-negative integer, got '$max'" >&2; exit 2; }
export RHEODEM=${RHEODEM:-build/rheodem}
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1}
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1

list=$(mktemp)
trap 'rm -f "$list"' EXIT
"$RHEODEM" sweep plan "$sweep" "${outdir[@]}" --pending --tsv --exe "$RHEODEM" > "$list"
total=$("$RHEODEM" sweep plan "$sweep" "${outdir[@]}" --count)
pending=$(wc -l < "$list")
[ "$max" -gt 0 ] && [ "$pending" -gt "$max" ] && { head -n "$max" "$list" > "$list.k"; mv "$list.k" "$list"; }
echo "sweep $sweep: $total points, $((total - pending)) finished, running $(wc -l < "$list") (${jobs} at a time)"

# One point: its command's output goes to NAME.log beside the run file; a non-zero exit leaves
# NAME.failed holding the exit code (removed when the point is retried).
run_point() {
  IFS=$'\t' read -r index name file marker cmd <<< "$1"
  mkdir -p "$(dirname "$file")"
  rm -f "$marker"
  local log=${file%.h5}.log start=$SECONDS rc=0
  eval "$cmd" > "$log" 2>&1 || rc=$?
  if [ $rc -ne 0 ]; then echo $rc > "$marker"; echo "FAILED $name (exit $rc, see $log)"; return; fi
  local opts=(); read -ra opts <<< "$SWEEP_OPTIONS"   # --out-dir/--table (paths without spaces)
  "$RHEODEM" sweep record "$SWEEP" "${opts[@]}" --point "$index" > /dev/null
  echo "done $name ($((SECONDS - start)) s)"
}
export SWEEP=$sweep SWEEP_OPTIONS="${outdir[*]:-}"
export -f run_point
status=0
xargs -d '\n' -r -P "$jobs" -n 1 bash -c 'run_point "$1"' _ < "$list" || status=$?
"$RHEODEM" sweep status "$sweep" "${outdir[@]}" | tail -n 1
exit $status
