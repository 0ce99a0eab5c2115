#!/usr/bin/env bash
# Resuming a half-finished local sweep runs only the missing points:
#   tests/test_sweep_resume.sh RHEODEM SOURCE_DIR
# Runs 2 of the 4 points of tests/sweep_tiny.toml, plants a truncated run file for a third
# (a killed run), resumes, and checks that exactly the two unfinished points ran again, the
# finished ones were left alone, and collect gathers all four.
set -euo pipefail
rheodem=$(realpath "$1"); cd "$2"
out=$(mktemp -d); trap 'rm -rf "$out"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
sweep=tests/sweep_tiny.toml
RHEODEM=$rheodem bash cluster/sweep_local.sh $sweep --out-dir "$out" --max 2 | tee "$out/first.txt"
[ "$(grep -c '^done ' "$out/first.txt")" = 2 ] || fail "the first pass should run 2 points"
finished=$("$rheodem" sweep status $sweep --out-dir "$out" | awk '$2 == "finished" {print $1}')
[ "$(echo "$finished" | wc -l)" = 2 ] || fail "2 points should be finished, got: $finished"
missing=$("$rheodem" sweep status $sweep --out-dir "$out" | awk '$2 == "missing" {print $1}')
first_missing=$(echo "$missing" | head -n 1)
head -c 100 "$out/$(echo "$finished" | head -n 1).h5" > "$out/$first_missing.h5"   # a killed run's file
for p in $finished; do stat -c %Y.%N "$out/$p.h5" >> "$out/stamps"; done
sleep 1.1  # so a rewrite would change the modification time
RHEODEM=$rheodem bash cluster/sweep_local.sh $sweep --out-dir "$out" | tee "$out/second.txt"
grep -q '4 points, 2 finished, running 2' "$out/second.txt" || fail "the resume should run only the 2 unfinished points"
ran=$(awk '$1 == "done" {print $2}' "$out/second.txt" | sort)
[ "$ran" = "$(echo "$missing" | sort)" ] || fail "resumed points '$ran' are not the missing ones '$missing'"
rm -f "$out/stamps2"; for p in $finished; do stat -c %Y.%N "$out/$p.h5" >> "$out/stamps2"; done
cmp -s "$out/stamps" "$out/stamps2" || fail "finished run files were rewritten"
"$rheodem" sweep collect $sweep --out-dir "$out" -o "$out/table.h5" --csv "$out/table.csv" --require-complete
[ "$(tail -n +2 "$out/table.csv" | wc -l)" = 4 ] || fail "the table should have 4 rows"
echo "PASS: resume ran only $(echo $ran)"
