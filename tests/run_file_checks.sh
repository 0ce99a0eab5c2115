# Sourced by the shell tests that compare run files (tests/test_huge_pages.sh,
# tests/test_thread_domains.sh), from the source directory.
#   fail MESSAGE      the test fails with MESSAGE
#   py, mpirun        Debian's Python with h5py; the 2-rank launcher
#   small_shear_run   the arguments of a short simple-shear run of 256 particles (about 3000
#                     steps, 3 snapshots), to which a test appends its own --set and -o
#   same_datasets A.h5 B.h5 [PREFIX]
#                     every dataset of the two files (under PREFIX) but /config bitwise equal,
#                     the same set of them, and, for whole files with a /steady group, its mu
#                     and pressure equal
fail() { echo "FAIL: $*" >&2; exit 1; }
py=/usr/bin/python3
mpirun=(mpirun -np 2 --oversubscribe)
small_shear_run=(run cases/simple_shear/default.toml --set particles.count=256 --set shear.inertial_number=0.1
                 --set shear.p_star=0.05 --set run.strain=0.3 --set steady.min_strain=0.1 --set steady.window_strain=0.15
                 --set output.snapshot_strain=0.1 --set output.quiet=true)
same_datasets() {
  /usr/bin/python3 - "$@" <<'PY' || fail "$1 and $2 differ"
import sys, h5py, numpy as np
prefix = sys.argv[3] if len(sys.argv) > 3 else ""
def datasets(path):
    out = {}
    h5py.File(path, "r").visititems(lambda k, v: out.__setitem__(k, v[()]) if isinstance(v, h5py.Dataset) and k.startswith(prefix) else None)
    return out
a, b = datasets(sys.argv[1]), datasets(sys.argv[2])
assert a.keys() == b.keys(), sorted(set(a) ^ set(b))
differ = [k for k in a if k != "config" and not np.array_equal(a[k], b[k])]
assert len(a) > 3 and not differ, differ
fa, fb = h5py.File(sys.argv[1], "r"), h5py.File(sys.argv[2], "r")
for key in ("mu", "pressure") if "steady" in fa and not prefix else ():
    x, y = fa["steady"].attrs[key], fb["steady"].attrs[key]
    assert x == y, f"/steady {key}: {x!r} against {y!r}"
print(f"{len(a)} datasets{' under ' + prefix if prefix else ''}, bitwise the same but /config")
PY
}
