#!/bin/bash
# cluster/checkpointed_job.sbatch outside SLURM: SIGUSR1 to the batch shell (what
# --signal=B:USR1 does) reaches both ranks through mpirun, they checkpoint and exit 3; running
# the script again resumes from the checkpoint and finishes (exit 0).
#   usage: test_checkpointed_job.sh RHEODEM_EXE SOURCE_DIR
set -u
exe=$1
src=$2
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
source "$src/tests/tiny_shear_scene.sh"
# strain 50: long enough (~3 s of shear on 2 idle cores, 0.06 s per unit of strain) that the
# signal always arrives before the end; strain 5 did not once the OpenMP runtime stopped making
# system calls at every region (0.3 s). RHEODEM_TEST_SHEAR_STRAIN (set under the thread
# sanitizer, which runs these scenes 40x slower): a shorter run with the same checks.
tiny_shear_scene 128 0.05 "${RHEODEM_TEST_SHEAR_STRAIN:-50.0}" "$dir/job.h5" "quiet = true" > "$dir/job.toml"
export RHEODEM="$exe" SLURM_NTASKS=2 OMPI_MCA_rmaps_base_oversubscribe=1
bash "$src/cluster/checkpointed_job.sbatch" "$dir/job.toml" > "$dir/log1.txt" 2>&1 &
job=$!
# The run file exists once the signal handlers are installed.
for _ in $(seq 200); do [ -e "$dir/job.h5" ] && break; sleep 0.1; done
sleep 0.5
kill -USR1 "$job"
wait "$job"; rc=$?
cat "$dir/log1.txt"
[ "$rc" -eq 3 ] || { echo "FAIL: first run exit code $rc, expected 3"; exit 1; }
ls "$dir"/job.ckpt.*.h5 > /dev/null 2>&1 || { echo "FAIL: no checkpoint written"; exit 1; }
bash "$src/cluster/checkpointed_job.sbatch" "$dir/job.toml" > "$dir/log2.txt" 2>&1; rc=$?
cat "$dir/log2.txt"
[ "$rc" -eq 0 ] || { echo "FAIL: resumed run exit code $rc"; exit 1; }
grep -q "restart from $dir/job.ckpt" "$dir/log2.txt" || { echo "FAIL: did not resume from the checkpoint"; exit 1; }
grep -q "steady state" "$dir/log2.txt" || { echo "FAIL: resumed run did not finish"; exit 1; }
echo "PASS"
