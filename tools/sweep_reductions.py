#!/usr/bin/python3
"""How far the default sweep's averaging window moves the results: for every finished run file
of the sweep, the time-series means of mu, phi and C over the window used (strain 0.5-2.5)
against a later, shorter window (strain 1.0-2.5) and against the first and second halves.
    /usr/bin/python3 tools/sweep_reductions.py [sweeps/simple_shear_default]
Prints a markdown table of relative differences in %, beside the steady-state standard error."""
import glob
import sys

import h5py
import numpy as np

if len(sys.argv) > 1 and sys.argv[1] in ("-h", "--help"):
    print(__doc__.strip())
    sys.exit(0)

run_dir = sys.argv[1] if len(sys.argv) > 1 else "sweeps/simple_shear_default"
print("| point | quantity | mean (0.5-2.5) ± err | 1.0-2.5 vs 0.5-2.5 | 1.5-2.5 vs 0.5-1.5 |")
print("|---|---|---|---|---|")
worst = {"mu": 0, "volume_fraction": 0, "coordination": 0}
for path in sorted(glob.glob(f"{run_dir}/*.h5")):
    try:
        f = h5py.File(path, "r")
    except OSError:
        continue
    if "steady" not in f:
        continue
    s = f["time_series/strain"][:]
    name = path.split("/")[-1][:-3]
    for col, key in (("mu", "mu"), ("volume_fraction", "phi"), ("coordination", "C")):
        y = f["time_series/" + col][:]
        mean = lambda a, b: np.mean(y[(s >= a) & (s <= b)])
        base = mean(0.5, 2.5)
        late = 100 * (mean(1.0, 2.5) / base - 1)
        halves = 100 * (mean(1.5, 2.5) / mean(0.5, 1.5) - 1)
        err = 100 * f["steady"].attrs[key + "_err"] / f["steady"].attrs[key]
        worst[col] = max(worst[col], abs(late))
        print(f"| {name} | {key} | {base:.4g} ± {err:.2f} % | {late:+.2f} % | {halves:+.2f} % |")
print()
print("largest |1.0-2.5 vs 0.5-2.5|: " + ", ".join(f"{k} {v:.2f} %" for k, v in worst.items()))
