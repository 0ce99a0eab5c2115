#!/usr/bin/env bash
# The re-execution on transparent huge pages (core/huge_pages.hpp):
#   tests/test_huge_pages.sh RHEODEM SOURCE_DIR
# 1. A run says in /build what it ran on: glibc.malloc.hugetlb=1 where the kernel gives huge
#    pages on request and glibc knows the setting, else why not; RHEODEM_HUGE_PAGES=0 and a
#    GLIBC_TUNABLES that already names the key are obeyed.
# 2. The re-executed program got the same arguments and computes the same trajectory: every
#    dataset of the run file but the config text (which names the output file) is bitwise the
#    same as the run on 4 KiB pages, on 1 rank and on 2 (mpirun: each rank re-executes itself).
set -euo pipefail
rheodem=$(realpath "$1"); cd "$2"
out=$(mktemp -d); trap 'rm -rf "$out"' EXIT
source tests/run_file_checks.sh  # fail, py, mpirun, small_shear_run, same_datasets
run=("${small_shear_run[@]}")
state() { "$py" -c "import sys, h5py; print(h5py.File(sys.argv[1], 'r')['build'].attrs['huge_pages'].decode())" "$1"; }

mode=$(sed -n 's/.*\[\(.*\)\].*/\1/p' /sys/kernel/mm/transparent_hugepage/enabled 2>/dev/null || true)
glibc_ok=$(getconf GNU_LIBC_VERSION | awk '{split($2, v, "."); print (v[1] > 2 || v[2] >= 35) ? 1 : 0}')
if [ "$mode" = madvise ] && [ "$glibc_ok" = 1 ]; then expected="glibc.malloc.hugetlb=1"; else expected=""; fi
echo "kernel transparent huge pages: '${mode:-unavailable}', $(getconf GNU_LIBC_VERSION); expected: '${expected:-off}'"

env -u GLIBC_TUNABLES -u RHEODEM_HUGE_PAGES "$rheodem" "${run[@]}" -o "$out/huge.h5" > "$out/huge.txt"
RHEODEM_HUGE_PAGES=0 env -u GLIBC_TUNABLES "$rheodem" "${run[@]}" -o "$out/small.h5" > /dev/null
GLIBC_TUNABLES=glibc.malloc.hugetlb=0 "$rheodem" "${run[@]}" -o "$out/user.h5" > /dev/null
s_huge=$(state "$out/huge.h5"); s_small=$(state "$out/small.h5"); s_user=$(state "$out/user.h5")
echo "default: '$s_huge'; RHEODEM_HUGE_PAGES=0: '$s_small'; GLIBC_TUNABLES=glibc.malloc.hugetlb=0: '$s_user'"
grep -q "huge pages: $s_huge" "$out/huge.txt" || fail "the run's header does not print the huge-page state"
if [ -n "$expected" ]; then
  [ "$s_huge" = "$expected" ] || fail "default run: '$s_huge', expected '$expected'"
  [ "$s_small" = "off (RHEODEM_HUGE_PAGES=0)" ] || fail "RHEODEM_HUGE_PAGES=0: '$s_small'"
  [ "$s_user" = "off (glibc.malloc.hugetlb=0)" ] || fail "the user's GLIBC_TUNABLES was overridden: '$s_user'"
else
  case "$s_huge" in off*|always*) ;; *) fail "no huge pages on request here, yet the run says '$s_huge'";; esac
fi
same_datasets "$out/huge.h5" "$out/small.h5"
same_datasets "$out/huge.h5" "$out/user.h5"

env -u GLIBC_TUNABLES -u RHEODEM_HUGE_PAGES "${mpirun[@]}" "$rheodem" "${run[@]}" -o "$out/huge2.h5" > /dev/null
RHEODEM_HUGE_PAGES=0 env -u GLIBC_TUNABLES "${mpirun[@]}" -x RHEODEM_HUGE_PAGES "$rheodem" "${run[@]}" -o "$out/small2.h5" > /dev/null
[ -z "$expected" ] || [ "$(state "$out/huge2.h5")" = "$expected" ] || fail "2 ranks: '$(state "$out/huge2.h5")'"
[ -z "$expected" ] || [ "$(state "$out/small2.h5")" = "off (RHEODEM_HUGE_PAGES=0)" ] || fail "2 ranks, opted out: '$(state "$out/small2.h5")'"
same_datasets "$out/huge2.h5" "$out/small2.h5"
echo "PASS"
