#!/usr/bin/env bash
# The target-error stop (steady.target_error, analysis/series/target_error.hpp):
#   tests/test_target_error.sh RHEODEM SOURCE_DIR
# 1. Loose targets: the run must stop on them, well before its strain cap, with every relative
#    error within its target, and not before min_strain + window_strain.
# 2. Impossible targets: the run must go on to run.strain and say so (stopped_by = strain_cap),
#    with the errors above the targets.
# 3. The loose run restarted from a checkpoint written before its stop must stop at the same step
#    with the same averages (bitwise), and a restart from its end checkpoint must not run on.
# 256 spheres at I = 0.1, p* = 0.05 (a point of tests/sweep_tiny.toml), a few seconds each.
set -euo pipefail
rheodem=$(realpath "$1"); cd "$2"
out=$(mktemp -d); trap 'rm -rf "$out"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
py=/usr/bin/python3
base=(cases/simple_shear/default.toml --set particles.count=256 --set shear.inertial_number=0.1 --set shear.p_star=0.05
      --set steady.min_strain=0.1 --set steady.window_strain=0.25 --set output.snapshot_strain=0 --set output.quiet=true)
steady() {  # FILE KEY...: the /steady attributes, one a line
  "$py" - "$@" <<'PY'
import sys, h5py
a = h5py.File(sys.argv[1], "r")["steady"].attrs
for k in sys.argv[2:]:
    v = a[k]
    print(v.decode() if isinstance(v, bytes) else (v if isinstance(v, str) else repr(float(v))))
PY
}

# 1. Loose targets, cap 3.
"$rheodem" run "${base[@]}" --set run.strain=3.0 --set 'steady.target_error={mu = 0.1, phi = 0.01, C = 0.05}' \
  --set checkpoint.interval_steps=100 --set checkpoint.keep=100 -o "$out/loose.h5" > "$out/loose.txt"
read -r why end start mu phi C steps < <(steady "$out/loose.h5" stopped_by window_end_strain window_start_strain \
  mu_rel_err phi_rel_err C_rel_err shear_steps | paste -sd' ')
echo "loose: stopped by $why at strain $end (window from $start), relative errors mu $mu phi $phi C $C, $steps steps"
[ "$why" = target_error ] || fail "loose targets: stopped by '$why', expected target_error"
"$py" -c "import sys; e,s,mu,phi,C=map(float,sys.argv[1:]); sys.exit(not (0.35-1e-6 <= e < 1.5 and abs(s-0.1)<1e-9 and mu<=0.1 and phi<=0.01 and C<=0.05))" \
  "$end" "$start" "$mu" "$phi" "$C" || fail "loose targets: stop at strain $end, window from $start, errors $mu $phi $C"
grep -q "stopped by: target_error" "$out/loose.txt" || fail "the run's summary does not say why it stopped"

# 2. Impossible targets, cap 0.4.
"$rheodem" run "${base[@]}" --set run.strain=0.4 --set 'steady.target_error={mu = 1e-5, C = 1e-5}' -o "$out/cap.h5" > /dev/null
read -r why2 end2 mu2 C2 tmu tphi < <(steady "$out/cap.h5" stopped_by window_end_strain mu_rel_err C_rel_err target_mu target_phi | paste -sd' ')
echo "cap: stopped by $why2 at strain $end2, relative errors mu $mu2 C $C2 (targets mu $tmu, phi $tphi)"
[ "$why2" = strain_cap ] || fail "impossible targets: stopped by '$why2', expected strain_cap"
"$py" -c "import sys; e,mu,C,t,tp=map(float,sys.argv[1:]); sys.exit(not (abs(e-0.4)<0.011 and mu>1e-5 and C>1e-5 and t==1e-5 and tp==0))" \
  "$end2" "$mu2" "$C2" "$tmu" "$tphi" || fail "impossible targets: end strain $end2 or errors $mu2 $C2 or recorded targets $tmu $tphi"

# 3. Restart from the last periodic checkpoint before the stop, and from the end checkpoint.
mapfile -t ckpts < <(ls "$out"/loose.ckpt.*.h5 | sort)
[ ${#ckpts[@]} -ge 3 ] || fail "expected several checkpoints, got ${#ckpts[@]}"
mid=${ckpts[$(( ${#ckpts[@]} - 2 ))]}   # the newest is the end checkpoint
keys="stopped_by shear_steps window_end_strain mu phi C mu_err phi_err C_err"
"$rheodem" run "${base[@]}" --set run.strain=3.0 --set 'steady.target_error={mu = 0.1, phi = 0.01, C = 0.05}' \
  --restart "$mid" -o "$out/again.h5" > /dev/null
[ "$(steady "$out/again.h5" $keys)" = "$(steady "$out/loose.h5" $keys)" ] || fail "restart from $(basename "$mid") decided differently"
"$rheodem" run "${base[@]}" --set run.strain=3.0 --set 'steady.target_error={mu = 0.1, phi = 0.01, C = 0.05}' \
  --restart "${ckpts[-1]}" -o "$out/end.h5" > /dev/null
[ "$(steady "$out/end.h5" $keys)" = "$(steady "$out/loose.h5" $keys)" ] || fail "restart from the end checkpoint ran on"

# 4. Bad values name the key, the value and what is allowed.
msg=$("$rheodem" check "${base[@]}" --set 'steady.target_error={mu = 1.5}' 2>&1 || true)
echo "$msg" | grep -q "steady.target_error.mu' = 1.5 is out of range: allowed (0, 1)" || fail "bad target: $msg"
msg=$("$rheodem" check "${base[@]}" --set 'steady.target_error={tau = 0.1}' 2>&1 || true)
echo "$msg" | grep -q "steady.target_error" || fail "unknown target: $msg"
echo "PASS: loose targets stop at strain $end, impossible ones at the cap $end2; restarts decide the same"
