#!/usr/bin/python3
"""Time series of a split-bottom run: the grains' mean angular velocity <omega>/Omega and the
wall torques in windows of the rotation (to see when the band is steady), and their means over
[FROM, end] with standard errors from block averages (blocks longer than the correlation time).

    tools/split_bottom_series_summary.py RUN.h5 [--window 0.2] [--from 1.0] [--blocks 5]
"""
import argparse

import h5py
import numpy as np


def block_mean(y, blocks):
    n = len(y) // blocks * blocks
    b = y[:n].reshape(blocks, -1).mean(axis=1)
    return b.mean(), b.std(ddof=1) / np.sqrt(blocks)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("run")
    ap.add_argument("--window", type=float, default=0.2, help="s per printed window")
    ap.add_argument("--from", dest="start", type=float, default=None, help="start of the mean (default: measure start)")
    ap.add_argument("--blocks", type=int, default=5)
    a = ap.parse_args()
    with h5py.File(a.run, "r") as f:
        ts = {k: f["time_series/" + k][:] for k in f["time_series"]}
        cfg = f["config"][()].decode()
    omega = 2 * np.pi * float(next(l.split("=")[1] for l in cfg.splitlines() if l.strip().startswith("revolutions_per_second")))
    start = a.start
    if start is None:
        start = float(next(l.split("=")[1].split("#")[0] for l in cfg.splitlines() if l.strip().startswith("start_time")))
    t = ts["time"]
    cols = [("mean_omega", 1 / omega, "<omega>/Omega")]
    if "torque_fixed_walls" in ts:
        ts["torque_sum"] = ts["torque_fixed_walls"] + ts["torque_rotating_walls"]
        cols += [("torque_fixed_walls", 1, "T_fixed (N m)"), ("torque_rotating_walls", 1, "T_rotating (N m)"),
                 ("torque_sum", 1, "T_fixed + T_rotating")]
    print("| t (s) | " + " | ".join(c[2] for c in cols) + " |")
    print("|---" * (len(cols) + 1) + "|")
    for lo in np.arange(0, t[-1] - 1e-9, a.window):
        m = (t > lo) & (t <= lo + a.window)
        print(f"| {lo:.2f}–{lo + a.window:.2f} | " + " | ".join(f"{ts[k][m].mean() * s:.4g}" for k, s, _ in cols) + " |")
    m = t > start
    print(f"\nmean over {start:g}–{t[-1]:.3g} s ({a.blocks} blocks):")
    for k, s, name in cols:
        mu, err = block_mean(ts[k][m] * s, a.blocks)
        print(f"  {name}: {mu:.5g} ± {err:.2g}")


if __name__ == "__main__":
    main()
