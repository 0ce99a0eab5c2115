#!/usr/bin/env bash
# Threads that work like ranks (parallel.threads, parallel/thread_team.hpp), through the program:
#   tests/test_thread_domains.sh RHEODEM SOURCE_DIR
# 1. One rank with 2 threads runs them as domains by default and says so (header, /build).
# 2. Its run file is the run file of 2 MPI ranks of one thread, dataset for dataset, bitwise:
#    time series, snapshots (the members' particles joined in member order, as the ranks' blocks),
#    live coarse graining and the steady-state results; the same for a split-bottom run.
# 3. parallel.threads = "shared" keeps the one-thread trajectory bitwise.
# 4. A checkpoint the team wrote (one block per member) continues bitwise, on 2 threads and on 2
#    MPI ranks alike.
# 5. "domains" with several MPI ranks is refused, naming the key, and so is a grid
#    (parallel.ranks_x/y/z) that does not fit the threads.
# 6. Bound to their CPUs where the process may run on exactly theirs (taskset); a warning where
#    it has fewer CPUs than threads.
set -euo pipefail
rheodem=$(realpath "$1"); cd "$2"
out=$(mktemp -d); trap 'rm -rf "$out"' EXIT
source tests/run_file_checks.sh  # fail, py, mpirun, small_shear_run, same_datasets
run=("${small_shear_run[@]}" --set checkpoint.interval_steps=150 --set checkpoint.keep=10
     --set 'cg.profile.coordinates="y"' --set cg.profile.width=1.0 --set cg.profile.ny=4
     --set cg.profile.interval_strain=0.02 --set cg.profile.window=3
     --set 'cg.box.coordinates="0d"' --set cg.box.interval_strain=0.02)
attr() { "$py" -c "import sys, h5py; v = h5py.File(sys.argv[1], 'r')[sys.argv[2]].attrs[sys.argv[3]]; print(v.decode() if isinstance(v, bytes) else v)" "$@"; }

# 1, 2: two threads as domains against two ranks.
OMP_NUM_THREADS=2 "$rheodem" "${run[@]}" -o "$out/team.h5" > "$out/team.txt"
grep -q "threads: 2 per rank, as domains" "$out/team.txt" || fail "the header does not say the threads run as domains"
grep -q "domain decomposition: 2 x 1 x 1 threads" "$out/team.txt" || fail "the header does not print the threads' grid"
[ "$(attr "$out/team.h5" build threads)" = domains ] || fail "/build threads: $(attr "$out/team.h5" build threads)"
OMP_NUM_THREADS=1 "${mpirun[@]}" -x OMP_NUM_THREADS "$rheodem" "${run[@]}" -o "$out/ranks.h5" > /dev/null
same_datasets "$out/team.h5" "$out/ranks.h5"
"$py" -c "
import sys, h5py, numpy as np
f = h5py.File(sys.argv[1], 'r')
snaps = [k for k in f['snapshots']]
ids = f['snapshots'][snaps[-1]]['id'][()]
assert len(snaps) >= 2 and len(ids) == 256 and len(np.unique(ids)) == 256, (len(snaps), len(ids))
assert len(f['cg']['profile']) > 0 and len(f['cg']['box']) > 0
print(len(snaps), 'snapshots of all 256 particles, live CG written')" "$out/team.h5"
# Under the thread sanitizer, which runs these scenes about 40 times slower, tests/CMakeLists.txt
# sets RHEODEM_TEST_SMALL_SCENES=1: the split-bottom cell is filled half as high (1758 grains
# instead of 3516; the fill is most of the run) and rotates a shorter time, with the same checks.
if [ "${RHEODEM_TEST_SMALL_SCENES:-0}" = 1 ]; then
  sb_scene=(--set geometry.fill_height=0.02 --set run.time=0.06 --set measure.start_time=0.02)
else
  sb_scene=(--set run.time=0.15 --set measure.start_time=0.05)
fi
sb=(run cases/split_bottom/coarse.toml "${sb_scene[@]}" --set output.quiet=true)
OMP_NUM_THREADS=2 "$rheodem" "${sb[@]}" -o "$out/sb_team.h5" > /dev/null
OMP_NUM_THREADS=1 "${mpirun[@]}" -x OMP_NUM_THREADS "$rheodem" "${sb[@]}" -o "$out/sb_ranks.h5" > /dev/null
same_datasets "$out/sb_team.h5" "$out/sb_ranks.h5" split_bottom
same_datasets "$out/sb_team.h5" "$out/sb_ranks.h5" time_series

# 3: shared threads follow the one-thread trajectory.
OMP_NUM_THREADS=1 "$rheodem" "${run[@]}" -o "$out/one.h5" > /dev/null
OMP_NUM_THREADS=2 "$rheodem" "${run[@]}" --set 'parallel.threads="shared"' -o "$out/shared.h5" > "$out/shared.txt"
grep -q "threads: 2 per rank, shared" "$out/shared.txt" || fail "the header does not say the threads are shared"
same_datasets "$out/one.h5" "$out/shared.h5"

# 4: the team's checkpoint continues bitwise on 2 threads and on 2 ranks (time series compared:
# a restarted run's file holds the snapshots from the restart on).
ckpt=$(ls "$out"/team.ckpt.*.h5 | sort | head -1)
[ -n "$ckpt" ] || fail "the team wrote no checkpoint"
"$py" -c "
import sys, h5py
step, last = h5py.File(sys.argv[1], 'r').attrs['step'], h5py.File(sys.argv[2], 'r')['time_series']['step'][-1]
assert step < last - 100, (step, last)
print('restart from step', step, 'of', last)" "$ckpt" "$out/team.h5"
[ "$(attr "$ckpt" / ranks)" = 2 ] || fail "the team's checkpoint holds $(attr "$ckpt" / ranks) blocks, expected 2"
cp "$out/team.h5" "$out/full.h5"
OMP_NUM_THREADS=2 "$rheodem" "${run[@]}" -o "$out/team.h5" --restart "$ckpt" > "$out/restart.txt"
grep -q "restart from" "$out/restart.txt" || fail "no restart"
same_datasets "$out/full.h5" "$out/team.h5" time_series
OMP_NUM_THREADS=1 "${mpirun[@]}" -x OMP_NUM_THREADS "$rheodem" "${run[@]}" -o "$out/ranks2.h5" --restart "$ckpt" > /dev/null
same_datasets "$out/full.h5" "$out/ranks2.h5" time_series

# 5: domains need one MPI rank.
set +e
OMP_NUM_THREADS=2 "${mpirun[@]}" -x OMP_NUM_THREADS "$rheodem" "${run[@]}" --set 'parallel.threads="domains"' \
  -o "$out/bad.h5" > "$out/bad.txt" 2>&1
rc=$?
set -e
[ "$rc" -ne 0 ] || fail "domains on 2 MPI ranks ran"
grep -q "config key 'parallel.threads' = \"domains\" needs one MPI rank" "$out/bad.txt" || fail "no message naming the key: $(cat "$out/bad.txt")"
# A grid that does not fit the threads: a config error naming the keys, the earlier output kept.
cp "$out/one.h5" "$out/kept.h5"
set +e
OMP_NUM_THREADS=2 "$rheodem" "${run[@]}" --set parallel.ranks_x=3 -o "$out/kept.h5" > "$out/grid.txt" 2>&1
rc=$?
set -e
[ "$rc" = 2 ] || fail "a 3 x 0 x 0 grid on 2 threads exited with $rc, expected 2"
grep -q "config keys 'parallel.ranks_x/y/z' = 3 x 0 x 0 do not fit 2 thread domains" "$out/grid.txt" || fail "no message naming the keys: $(cat "$out/grid.txt")"
cmp -s "$out/one.h5" "$out/kept.h5" || fail "the refused run touched the earlier output"
# 6. Threads bound to their CPUs where the process has exactly theirs; a warning where it has
#    fewer CPUs than threads (as under mpirun's default binding of a rank to one core).
two=$("$py" -c "import os; print(','.join(map(str, sorted(os.sched_getaffinity(0))[:2])))")  # this process's first two CPUs
if command -v taskset > /dev/null && [[ "$two" == *,* ]]; then
  OMP_NUM_THREADS=2 taskset -c "$two" "$rheodem" "${run[@]}" -o "$out/bound.h5" > "$out/bound.txt"
  grep -q "bound to CPUs: $two)" "$out/bound.txt" || fail "2 threads on 2 CPUs are not bound to $two: $(grep threads: "$out/bound.txt")"
  [ "$(attr "$out/bound.h5" build thread_binding)" = "$two" ] || fail "/build thread_binding: $(attr "$out/bound.h5" build thread_binding)"
  OMP_NUM_THREADS=2 taskset -c "${two%%,*}" "$rheodem" "${run[@]}" -o "$out/onecpu.h5" > "$out/onecpu.txt" 2> "$out/onecpu.err"
  grep -q "bound to CPUs: none" "$out/onecpu.txt" || fail "2 threads on one CPU are bound"
  grep -q "warning: 2 threads per rank, but this process may run on only 1 CPU" "$out/onecpu.err" || fail "no warning for 2 threads on one CPU: $(cat "$out/onecpu.err")"
fi
echo "thread domains: all checks passed"
