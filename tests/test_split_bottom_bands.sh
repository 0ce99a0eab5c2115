#!/usr/bin/env bash
# tools/split_bottom_bands_table.py on a short coarse split-bottom run:
#   tests/test_split_bottom_bands.sh RHEODEM SOURCE_DIR
# The table has exactly the columns of docs/paper_comparison.md; its band-centre I, p*, phi, mu,
# C equal the run's own /split_bottom/band_centre values (the same node selection), its R_c and W
# the run's erf fits, and strain_in_window is the band-centre strain rate times the window. About
# 15 s (coarse cell, 0.3 s of rotation).
set -euo pipefail
rheodem=$(realpath "$1"); cd "$2"
out=$(mktemp -d); trap 'rm -rf "$out"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
"$rheodem" run cases/split_bottom/coarse.toml --set run.time=0.3 --set measure.start_time=0.1 --set output.quiet=true \
  -o "$out/sb.h5" > /dev/null
/usr/bin/python3 tools/split_bottom_bands_table.py "$out/sb.h5" -o "$out/bands.csv" > /dev/null 2>&1
expected="omega_rev_s,gravity,z_mm,H_mm,Rc_mm,Rc_err,W_mm,W_err,I,p_star,phi,phi_err,mu,mu_err,C,C_err,strain_in_window"
[ "$(head -n 1 "$out/bands.csv")" = "$expected" ] || fail "columns: $(head -n 1 "$out/bands.csv")"
/usr/bin/python3 - "$out/sb.h5" "$out/bands.csv" <<'PY' || fail "table values differ from the run file"
import csv, sys
import h5py, numpy as np
f = h5py.File(sys.argv[1], "r")["split_bottom"]
rows = list(csv.DictReader(open(sys.argv[2])))
assert len(rows) >= 3, f"{len(rows)} rows"
z = f["band/z"][:]
rate, count, p = f["fields/strain_rate"][:], f["fields/count"][:], f["fields/pressure"][:]
nr = len(f["grid/r"][:])
for r in rows:
    k = int(np.argmin(abs(z * 1e3 - float(r["z_mm"]))))
    assert abs(z[k] * 1e3 - float(r["z_mm"])) < 1e-3
    for col, key, scale in (("I", "band_centre/I", 1), ("p_star", "band_centre/p_star", 1), ("phi", "band_centre/phi", 1),
                            ("mu", "band_centre/mu", 1), ("C", "band_centre/C", 1), ("Rc_mm", "band/centre", 1e3),
                            ("W_mm", "band/width", 1e3), ("Rc_err", "band/centre_err", 1e3)):
        v = f[key][k] * scale
        assert abs(float(r[col]) - v) <= 1e-5 * abs(v), (col, r[col], v)
    assert float(r["omega_rev_s"]) == 0.5 and float(r["gravity"]) == 9.81
    # strain in the window: mean strain rate of the nodes above half the row's largest, x 0.2 s
    row = slice(k * nr, (k + 1) * nr)
    ok = (count[row] >= 0.5) & np.isfinite(rate[row])
    sel = ok & (rate[row] > 0.5 * rate[row][ok].max()) & (p[row] > 0)
    strain = rate[row][sel].mean() * 0.2
    assert abs(float(r["strain_in_window"]) - strain) < 1e-4 * strain, (r["strain_in_window"], strain)
    assert float(r["phi_err"]) > 0 and float(r["C_err"]) > 0
print("ok")
PY
echo "PASS: bands table of $(($(wc -l < "$out/bands.csv") - 1)) heights matches the run file"
