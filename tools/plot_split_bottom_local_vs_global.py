#!/usr/bin/python3
"""Local rheology in the split-bottom shear band against the simple-shear (global) fits.

Reads the (r, z) CG fields of one or more split-bottom run files (/split_bottom/fields), takes
the band-centre nodes (strain rate above --rate-fraction of the largest at each height, at
least --min-count grains per node, and at least --cutoffs kernel cut-offs 3w below the free
surface H = 2<z> and above the floor's wall layer: nearer, the kernel reaches into the empty
space above the surface or into the wall particles, and phi, p and I are biased), and divides their local phi and mu by the simple-shear
models phi_soft(I, p*) and mu_soft(I, p*) of docs/results/simple_shear_fit.json (the variant of
the grains' size ratio). Plots the ratios against local I, for p* below and above --p-split,
and prints the mean and range of the ratios for I below and above --i-split.

  tools/plot_split_bottom_local_vs_global.py RUN.h5 [RUN2.h5 ...] -o docs/split_bottom_local_vs_global.png
"""
import argparse
import json
import sys

import h5py
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np


def load_models(path, variant):
    fits = json.load(open(path))["fits"]
    models = {}
    for f in fits:
        if f["variant"] == variant and f["model"] in ("phi_soft", "mu_soft"):
            models[f["model"]] = {k: v["value"] for k, v in f["parameters"].items()}
    missing = {"phi_soft", "mu_soft"} - set(models)
    if missing:
        sys.exit(f"{path}: no {', '.join(sorted(missing))} fit for variant '{variant}'")
    return models


def phi_model(m, I, ps):
    return m["phi0"] * (1 - I / m["I_phi"]) * (1 + ps / m["p_star_phi"])


def mu_model(m, I, ps):
    return m["mu0"] * (1 + (m["mu_inf"] / m["mu0"] - 1) / (1 + m["I_mu"] / I)) * (1 - np.sqrt(ps / m["p_star_mu"]))


def band_nodes(path, rate_fraction, min_count, cutoffs):
    """Local I, p*, phi, mu of the band-centre nodes of one run file."""
    with h5py.File(path, "r") as h:
        g = h["/split_bottom"]
        nr = g["grid/r"].shape[0]
        z = np.asarray(g["grid/z"])
        margin = cutoffs * 3 * g.attrs["cg_width"]
        inside = (z >= margin) & (z <= g.attrs["settled_height"] - margin)
        f = {k: np.asarray(g["fields/" + k]).reshape(-1, nr)
             for k in ("count", "strain_rate", "inertial_number", "p_star", "volume_fraction", "mu")}
    out = {k: [] for k in ("I", "p_star", "phi", "mu")}
    for k in range(f["count"].shape[0]):
        ok = (f["count"][k] >= min_count) & np.isfinite(f["strain_rate"][k])
        if not inside[k] or not ok.any():
            continue
        rate = np.where(ok, f["strain_rate"][k], 0.0)
        sel = ok & (rate > rate_fraction * rate.max()) & (f["p_star"][k] > 0)
        out["I"] += list(f["inertial_number"][k][sel])
        out["p_star"] += list(f["p_star"][k][sel])
        out["phi"] += list(f["volume_fraction"][k][sel])
        out["mu"] += list(f["mu"][k][sel])
    return {k: np.array(v) for k, v in out.items()}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="+", help="split-bottom run files (HDF5)")
    ap.add_argument("--fits", default="docs/results/simple_shear_fit.json")
    ap.add_argument("--variant", default="w2", help="simple-shear variant (size ratio w): w2 or w3")
    ap.add_argument("--rate-fraction", type=float, default=0.5)
    ap.add_argument("--min-count", type=float, default=0.5, help="grains per node and sample")
    ap.add_argument("--cutoffs", type=float, default=1.0,
                    help="distance from the free surface and the floor, in kernel cut-offs 3w")
    ap.add_argument("--p-split", type=float, default=0.01)
    ap.add_argument("--i-split", type=float, default=0.1)
    ap.add_argument("-o", "--output", required=True)
    a = ap.parse_args()
    models = load_models(a.fits, a.variant)
    data = {k: [] for k in ("I", "p_star", "phi", "mu")}
    for run in a.runs:
        d = band_nodes(run, a.rate_fraction, a.min_count, a.cutoffs)
        for k in data:
            data[k] += list(d[k])
    d = {k: np.array(v) for k, v in data.items()}
    if d["I"].size == 0:
        sys.exit("no band-centre nodes in " + ", ".join(a.runs))
    ratio = {"phi": d["phi"] / phi_model(models["phi_soft"], d["I"], d["p_star"]),
             "mu": d["mu"] / mu_model(models["mu_soft"], d["I"], d["p_star"])}
    low = d["p_star"] < a.p_split
    fig, axes = plt.subplots(2, 2, figsize=(9, 7), sharex=True, sharey="row")
    for col, (mask, label) in enumerate([(low, f"p* < {a.p_split:g}"), (~low, f"p* > {a.p_split:g}")]):
        for row, q in enumerate(("phi", "mu")):
            ax = axes[row, col]
            ax.semilogx(d["I"][mask], ratio[q][mask], "o", ms=4)
            ax.axhline(1.0, color="k", lw=0.8)
            ax.axvline(a.i_split, color="0.7", lw=0.8, ls=":")
            ax.set_title(f"{label} ({mask.sum()} nodes)", fontsize=9)
            ax.set_ylabel({"phi": r"$\phi_{local} / \phi(I, p^*)$", "mu": r"$\mu_{local} / \mu(I, p^*)$"}[q])
            if row == 1:
                ax.set_xlabel("local I")
            for lo_i in (True, False):
                sel = mask & ((d["I"] < a.i_split) if lo_i else (d["I"] >= a.i_split))
                name = f"{q} ratio, {label}, I {'<' if lo_i else '>'} {a.i_split:g}"
                if sel.any():
                    v = ratio[q][sel]
                    print(f"{name}: n = {sel.sum()}, mean = {v.mean():.3f}, range = [{v.min():.3f}, {v.max():.3f}]")
                else:
                    print(f"{name}: n = 0")
    fig.suptitle("split-bottom band centre vs simple-shear fits (" + a.variant + "): " +
                 ", ".join(r.split("/")[-1] for r in a.runs), fontsize=9)
    fig.tight_layout()
    fig.savefig(a.output, dpi=120)
    print(f"p* range {d['p_star'].min():.4g} .. {d['p_star'].max():.4g}, I range {d['I'].min():.4g} .. {d['I'].max():.4g}")


if __name__ == "__main__":
    main()
