#!/usr/bin/python3
"""Local over simple-shear phi and mu in the split-bottom band centre, against local I, for
p* < 0.01 and p* > 0.01.

    tools/plot_split_bottom_study.py [--bands CSV] [--fit JSON] [--variant w2] [-o PNG]

Reads the band table of tools/split_bottom_bands_table.py (default
docs/results/split_bottom_bands.csv) and the simple-shear fits (default
docs/results/simple_shear_fit.json, variant w2: the split-bottom cell's w = 2), divides each row's
band-centre phi and mu by phi_soft and mu_soft at the row's own I and p*, and plots them with
their errors, with the study's bands (phi: +-2 %, and +5 % for p* > 0.01; mu: +-5 %). Prints the
mean and range of each ratio per p* class.
"""
import argparse
import csv
import json

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np


def phi_soft(I, ps, p):
    return p["phi0"] * (1 - I / p["I_phi"]) * (1 + ps / p["p_star_phi"])


def mu_soft(I, ps, p):
    return p["mu0"] * (1 + (p["mu_inf"] / p["mu0"] - 1) / (1 + p["I_mu"] / I)) * (1 - np.sqrt(ps / p["p_star_mu"]))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], epilog=__doc__.split("\n\n", 2)[2],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bands", default="docs/results/split_bottom_bands.csv")
    ap.add_argument("--fit", default="docs/results/simple_shear_fit.json")
    ap.add_argument("--variant", default="w2")
    ap.add_argument("-o", "--output", default="docs/results/figures/split_bottom_local_vs_global.png")
    args = ap.parse_args()
    with open(args.bands) as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise SystemExit(f"{args.bands} has no rows")
    col = lambda k: np.array([float(r[k]) for r in rows])
    with open(args.fit) as f:
        fits = {x["model"]: {k: v["value"] for k, v in x["parameters"].items()} for x in json.load(f)["fits"]
                if x["variant"] == args.variant}
    I, ps = col("I"), col("p_star")
    ratios = {"phi": (col("phi") / phi_soft(I, ps, fits["phi_soft"]), col("phi_err") / phi_soft(I, ps, fits["phi_soft"])),
              "mu": (col("mu") / mu_soft(I, ps, fits["mu_soft"]), col("mu_err") / mu_soft(I, ps, fits["mu_soft"]))}
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.8))
    classes = [(ps < 0.01, "p* < 0.01", "o", "C0"), (ps >= 0.01, "p* > 0.01", "s", "C3")]
    for ax, (q, (r, e)) in zip(axes, ratios.items()):
        for sel, label, marker, colour in classes:
            if sel.any():
                ax.errorbar(I[sel], r[sel], yerr=e[sel], fmt=marker, color=colour, ms=4, label=label)
                print(f"{q}/{q}_soft, {label}: {sel.sum()} rows, mean {r[sel].mean():.3f}, "
                      f"range [{r[sel].min():.3f}, {r[sel].max():.3f}]")
        band = 0.02 if q == "phi" else 0.05
        ax.axhspan(1 - band, 1 + band, color="grey", alpha=0.2, lw=0)
        if q == "phi":
            ax.axhline(1.05, color="C3", lw=0.8, ls="--")
        ax.axhline(1, color="k", lw=0.8)
        ax.set_xscale("log")
        ax.set_xlabel("local I")
        ax.set_ylabel(f"local {q} / {q}_soft(I, p*)")
        ax.legend(fontsize=7)
    axes[0].set_title("band ±2 %; dashed +5 %", fontsize=9)
    axes[1].set_title("band ±5 %", fontsize=9)
    fig.tight_layout()
    fig.savefig(args.output, dpi=110)
    print(args.output)


if __name__ == "__main__":
    main()
