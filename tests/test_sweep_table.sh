#!/usr/bin/env bash
# A sweep that spans machines (sweep.table, rheodem sweep record, cluster/sweep_local.sh):
#   tests/test_sweep_table.sh RHEODEM SOURCE_DIR
# 1. Runs 2 of the 4 points of tests/sweep_tiny.toml with a table: the table gets their 2 rows.
# 2. Deletes every run file (another machine, only the committed table travels): status lists the
#    2 points as in_table; the runner runs only the 2 others, leaves the 2 rows as they were, keeps
#    the rows in the sweep's point order and
#    ends with 4 rows; collect gathers all 4 (2 of them from the table).
# 3. A point interrupted here (its run file truncated, a checkpoint from the middle of its run
#    left beside it) resumes from that checkpoint and ends with the same averages as a run that
#    was never interrupted.
set -euo pipefail
rheodem=$(realpath "$1"); cd "$2"
out=$(mktemp -d); trap 'rm -rf "$out"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
sweep=$out/sweep.toml
sed -e "s|^output_dir = .*|output_dir = \"$out/runs\"\ntable = \"$out/table.csv\"|" tests/sweep_tiny.toml > "$sweep"
grep -q '^table = ' "$sweep" || fail "could not write the sweep file"
rows() { tail -n +2 "$out/table.csv" | sort; }

RHEODEM=$rheodem bash cluster/sweep_local.sh "$sweep" --max 2 > "$out/first.txt"
[ "$(grep -c '^done ' "$out/first.txt")" = 2 ] || fail "the first pass should run 2 points: $(cat "$out/first.txt")"
[ "$(rows | wc -l)" = 2 ] || fail "the table should hold the 2 finished rows, has: $(rows)"
rows > "$out/rows_first"
first=$(cut -d, -f2 "$out/rows_first" | sort)

rm -rf "$out/runs"
"$rheodem" sweep status "$sweep" > "$out/status.txt"
[ "$(awk '$2 == "in_table" {print $1}' "$out/status.txt" | sort)" = "$first" ] || fail "status: $(cat "$out/status.txt")"
RHEODEM=$rheodem bash cluster/sweep_local.sh "$sweep" > "$out/second.txt"
grep -q '4 points, 2 finished, running 2' "$out/second.txt" || fail "the second pass should run only 2 points: $(cat "$out/second.txt")"
ran=$(awk '$1 == "done" {print $2}' "$out/second.txt" | sort)
[ -z "$(comm -12 <(echo "$ran") <(echo "$first"))" ] || fail "points in the table ran again: $ran"
[ "$(rows | wc -l)" = 4 ] || fail "the table should have 4 rows: $(rows)"
for n in $first; do
  grep -qxF "$(grep "^w2,$n," "$out/rows_first")" "$out/table.csv" || fail "the row of $n changed"
done
order=$(tail -n +2 "$out/table.csv" | cut -d, -f2 | paste -sd' ')
[ "$order" = "w2_I0.1_ps0.01 w2_I0.1_ps0.05 w2_I0.3_ps0.01 w2_I0.3_ps0.05" ] || fail "rows not in the sweep's point order: $order"
"$rheodem" sweep collect "$sweep" -o "$out/collected.h5" --csv "$out/collected.csv" --require-complete > /dev/null
[ "$(tail -n +2 "$out/collected.csv" | sort)" = "$(rows)" ] || fail "collect differs from the recorded table"
[ -z "$("$rheodem" sweep plan "$sweep" --pending --tsv)" ] || fail "plan --pending lists points although all are recorded"

# 3. Resume from a checkpoint. The same point run uninterrupted with periodic checkpoints.
line=$("$rheodem" sweep plan "$sweep" --point 0 --tsv --exe "$rheodem")
IFS=$'\t' read -r index name file marker cmd <<< "$line"
grep -v "^w2,$name," "$out/table.csv" > "$out/t" && mv "$out/t" "$out/table.csv"   # not recorded anywhere
rm -f "$out"/runs/*
eval "$cmd --set checkpoint.interval_steps=40 --set checkpoint.keep=100" > /dev/null
cp "$file" "$out/uninterrupted.h5"
mapfile -t ckpts < <(ls "${file%.h5}".ckpt.*.h5 | sort)
[ ${#ckpts[@]} -ge 3 ] || fail "expected several checkpoints, got ${#ckpts[@]}"
for ((k = ${#ckpts[@]} / 2 + 1; k < ${#ckpts[@]}; ++k)); do rm -f "${ckpts[$k]}"; done   # killed half-way
head -c 100 "$out/uninterrupted.h5" > "$file"
RHEODEM=$rheodem bash cluster/sweep_local.sh "$sweep" > "$out/third.txt"
grep -q "done $name" "$out/third.txt" || fail "the interrupted point did not run: $(cat "$out/third.txt")"
grep -q "^restart from .*$(basename "${ckpts[${#ckpts[@]} / 2]}")" "${file%.h5}.log" || fail "the point did not resume: $(head -n 5 "${file%.h5}.log")"
same=$(/usr/bin/python3 -c "
import sys, h5py
a, b = (h5py.File(f, 'r')['steady'].attrs for f in sys.argv[1:])
print(all(a[k] == b[k] for k in ('mu', 'phi', 'C', 'mu_err', 'shear_steps')))" "$file" "$out/uninterrupted.h5")
[ "$same" = True ] || fail "the resumed point's averages differ from the uninterrupted run's"
[ "$(rows | wc -l)" = 4 ] || fail "the resumed point's row was not recorded"
echo "PASS: skipped $(echo $first), ran $(echo $ran); $name resumed from its checkpoint"
