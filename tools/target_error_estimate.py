#!/usr/bin/python3
"""Estimate, from a committed sweep table, what the target-error stop would have saved against
the table's fixed strain at equal errors.

    tools/target_error_estimate.py [docs/results/simple_shear_sweep_default.csv] [--min-window 0.5]

The fixed-strain sweep guarantees, for each of mu, phi, C, the largest relative error any of its
points reached (the targets that the same sweep with steady.target_error would need to match
it). A point whose errors are smaller reaches them in a shorter window: relative errors of block
averages fall as 1/sqrt(window), so it needs window_i = max_q window (err_iq / target_q)^2, at
least --min-window. The saving is 1 - sum(shear steps_i x (min_strain + window_i)/strain) /
sum(shear steps), with min_strain = strain - window of the table (strain_averaged). An estimate
from the scaling law, not a measurement: cases/simple_shear/target_error_saving.sh measures it.
"""
import argparse
import csv

import numpy as np


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], epilog=__doc__.split("\n\n", 2)[2],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("table", nargs="?", default="docs/results/simple_shear_sweep_default.csv")
    ap.add_argument("--min-window", type=float, default=0.5, help="shortest window a target run checks (strain)")
    ap.add_argument("--min-strain", type=float, default=0.5, help="the sweep's steady.min_strain")
    args = ap.parse_args()
    rows = list(csv.DictReader(open(args.table)))
    col = lambda k: np.array([float(r[k]) for r in rows])
    window, steps = col("strain_averaged"), col("shear_steps")
    rel = {q: col(q + "_err") / np.abs(col(q)) for q in ("mu", "phi", "C")}
    targets = {q: rel[q].max() for q in rel}
    need = np.maximum.reduce([window * (rel[q] / targets[q]) ** 2 for q in rel] + [np.full(len(rows), args.min_window)])
    need = np.minimum(need, window)
    total = args.min_strain + window
    saved_steps = steps * (args.min_strain + need) / total
    print(f"{len(rows)} points of {args.table}; targets = the fixed sweep's largest relative errors: "
          + ", ".join(f"{q} {100 * t:.3g} %" for q, t in targets.items()))
    print(f"windows needed: {need.min():.2f} .. {need.max():.2f} strain (fixed: {window.min():.2f} .. {window.max():.2f})")
    print(f"estimated saving: {100 * (1 - saved_steps.sum() / steps.sum()):.0f} % of the shear steps")


if __name__ == "__main__":
    main()
