#!/usr/bin/python3
"""The study's seven simple-shear figures for one size distribution, from a sweep table and its fits.

    tools/plot_study_figures.py --w 2 [--figure all] [--table CSV] [--fit JSON] [--out DIR]

Figures (PNG in --out, named simple_shear_w<W>_<figure>.png):
  phi_vs_I        phi against I, one curve (phi_soft) per p*
  phi_vs_pstar    phi against p*, one curve (phi_soft) per shear rate, along that rate's I(p*)
  phi_ratio       phi / phi_soft against I, with +-2 % and +-3 % bands
  mu_vs_I         mu against I, one curve (mu_soft) per p*
  mu_ratio        mu / mu_soft against I, with a +-5 % band
  C_vs_I          C against I, the default C model (solid) and the study's eq. 4, C_published (dashed)
  C_ratio         C / C-model against I for both, with +-5 % and +-25 % bands
Points are the table's rows of that w inside the fits' cuts (I < 0.5, p* < 0.1), with their
standard errors; curves are evaluated from the fitted constants in the fit JSON (rheodem fit).
"""
import argparse
import csv
import json
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

FIGURES = ["phi_vs_I", "phi_vs_pstar", "phi_ratio", "mu_vs_I", "mu_ratio", "C_vs_I", "C_ratio"]

# The models of sweeps/rheology_fit.cpp, written out again for plotting.
MODELS = {
    "mu_soft": lambda I, ps, p: p["mu0"] * (1 + (p["mu_inf"] / p["mu0"] - 1) / (1 + p["I_mu"] / I))
    * (1 - np.sqrt(ps / p["p_star_mu"])),
    "phi_soft": lambda I, ps, p: p["phi0"] * (1 - I / p["I_phi"]) * (1 + ps / p["p_star_phi"]),
    "C_published": lambda I, ps, p: p["C0"] * (1 - I / p["I_C"]) * (1 + (ps / p["p_star_C"]) ** p["alpha"]),
    "C_additive": lambda I, ps, p: p["C0"] * (1 + (ps / p["p_star_C"]) ** p["alpha"] - (I / p["I_C"]) ** p["beta"]),
    "C_jamming": lambda I, ps, p: p["C_J"] + p["A"] * np.sqrt(ps) - p["B"] * I ** p["beta"] * ps ** p["gamma"],
    "C_jamming4": lambda I, ps, p: p["C_J"] + p["A"] * np.sqrt(ps) - p["B"] * I ** p["beta"],
}


def read_table(path, w, cuts):
    with open(path) as f:
        rows = [r for r in csv.DictReader(f) if abs(float(r["w"]) - w) < 1e-9]
    rows = [r for r in rows if float(r["I"]) < cuts["I_max"] and float(r["p_star"]) < cuts["p_star_max"]]
    if not rows:
        raise SystemExit(f"no rows with w = {w} inside the cuts in {path}")
    t = {k: np.array([float(r[k]) for r in rows]) for k in rows[0] if k not in ("variant", "name")}
    t["variant"] = rows[0]["variant"]
    return t


class Fits:
    def __init__(self, path, variant):
        with open(path) as f:
            j = json.load(f)
        self.cuts = j["cuts"]
        self.default_C = j["default_C_model"]
        self.params = {x["model"]: {k: v["value"] for k, v in x["parameters"].items()} for x in j["fits"]
                       if x["variant"] == variant}

    def __call__(self, model, I, ps):
        return MODELS[model](np.asarray(I, float), np.asarray(ps, float), self.params[model])


def groups(values):
    """The distinct values, to 4 significant digits (select with same())."""
    return sorted(set(float(f"{v:.4g}") for v in values))


def same(values, v):
    return np.isclose(values, v, rtol=1e-3, atol=0)


def colours(n):
    return plt.cm.viridis(np.linspace(0, 0.9, max(n, 1)))


def curves_per_pstar(ax, t, fits, quantity, model):
    ps_values = groups(t["p_star_target"])
    I_line = np.logspace(np.log10(t["I"].min() / 1.5), np.log10(min(0.5, t["I"].max() * 1.5)), 100)
    for c, ps in zip(colours(len(ps_values)), ps_values):
        sel = same(t["p_star_target"], ps)
        ax.errorbar(t["I"][sel], t[quantity][sel], yerr=t[quantity + "_err"][sel], fmt="o", color=c, ms=4,
                    label=f"p* = {ps:g}")
        ax.plot(I_line, fits(model, I_line, np.mean(t["p_star"][sel])), "-", color=c, lw=1)
    ax.set_xscale("log")
    ax.set_xlabel("I")


def ratio_plot(ax, t, fits, quantity, model, bands, marker="o", label_prefix=""):
    ps_values = groups(t["p_star_target"])
    for c, ps in zip(colours(len(ps_values)), ps_values):
        sel = same(t["p_star_target"], ps)
        model_value = fits(model, t["I"][sel], t["p_star"][sel])
        ax.errorbar(t["I"][sel], t[quantity][sel] / model_value, yerr=t[quantity + "_err"][sel] / model_value,
                    fmt=marker, color=c, ms=4, label=f"{label_prefix}p* = {ps:g}")
    for b, style in bands:
        ax.axhspan(1 - b, 1 + b, color="grey", alpha=style, lw=0)
    ax.axhline(1, color="k", lw=0.8)
    ax.set_xscale("log")
    ax.set_xlabel("I")


def figure(name, t, fits, w):
    fig, ax = plt.subplots(figsize=(5.5, 4))
    C = fits.default_C
    if name == "phi_vs_I":
        curves_per_pstar(ax, t, fits, "phi", "phi_soft")
        ax.set_ylabel("φ")
        ax.set_title(f"w = {w:g}: φ(I), lines phi_soft", fontsize=9)
    elif name == "phi_vs_pstar":
        # One curve per shear rate (the study's grid); a sweep in I (more distinct rates) per I.
        key, symbol = ("gammadot", "γ̇") if len(groups(t["gammadot"])) <= 9 else ("I_target", "I")
        values = groups(t[key])
        ps_line = np.logspace(np.log10(t["p_star"].min() / 1.3), np.log10(min(0.1, t["p_star"].max() * 1.3)), 100)
        for c, gd in zip(colours(len(values)), values):
            sel = same(t[key], gd)
            ax.errorbar(t["p_star"][sel], t["phi"][sel], yerr=t["phi_err"][sel], fmt="o", color=c, ms=4,
                        label=f"{symbol} = {gd:.3g}")
            # phi_soft along the group: at a fixed shear rate I = gammadot d sqrt(rho / p) falls as
            # p*^-1/2, so the curve follows I = <I sqrt(p*)> / sqrt(p*); at a fixed I, that I
            if key == "gammadot":
                I_line = np.mean(t["I"][sel] * np.sqrt(t["p_star"][sel])) / np.sqrt(ps_line)
            else:
                I_line = np.full_like(ps_line, np.mean(t["I"][sel]))
            ax.plot(ps_line, fits("phi_soft", I_line, ps_line), "-", color=c, lw=1)
        ax.set_xscale("log")
        ax.set_xlabel("p*")
        ax.set_ylabel("φ")
        ax.set_title(f"w = {w:g}: φ(p*), lines phi_soft along each group" + (" (I ∝ p*^-1/2)" if key == "gammadot" else ""),
                     fontsize=9)
    elif name == "phi_ratio":
        ratio_plot(ax, t, fits, "phi", "phi_soft", [(0.03, 0.15), (0.02, 0.25)])
        ax.set_ylabel("φ / φ_soft(I, p*)")
        ax.set_title(f"w = {w:g}: bands ±2 % (dark) and ±3 %", fontsize=9)
    elif name == "mu_vs_I":
        curves_per_pstar(ax, t, fits, "mu", "mu_soft")
        ax.set_ylabel("μ")
        ax.set_title(f"w = {w:g}: μ(I), lines mu_soft", fontsize=9)
    elif name == "mu_ratio":
        ratio_plot(ax, t, fits, "mu", "mu_soft", [(0.05, 0.2)])
        ax.set_ylabel("μ / μ_soft(I, p*)")
        ax.set_title(f"w = {w:g}: band ±5 %", fontsize=9)
    elif name == "C_vs_I":
        curves_per_pstar(ax, t, fits, "C", C)
        ps_values = groups(t["p_star_target"])
        I_line = np.logspace(np.log10(t["I"].min() / 1.5), np.log10(min(0.5, t["I"].max() * 1.5)), 100)
        for c, ps in zip(colours(len(ps_values)), ps_values):
            sel = same(t["p_star_target"], ps)
            ax.plot(I_line, fits("C_published", I_line, np.mean(t["p_star"][sel])), "--", color=c, lw=0.8)
        ax.set_ylabel("C")
        ax.set_title(f"w = {w:g}: C(I), solid {C}, dashed eq. 4 (C_published)", fontsize=9)
    elif name == "C_ratio":
        ratio_plot(ax, t, fits, "C", C, [(0.25, 0.08), (0.05, 0.2)], "o", f"{C}, ")
        ratio_plot(ax, t, fits, "C", "C_published", [], "x", "eq. 4, ")
        ax.set_ylabel("C / C-model(I, p*)")
        ax.set_title(f"w = {w:g}: o {C}, x eq. 4; bands ±5 % and ±25 %", fontsize=9)
    ax.legend(fontsize=6, ncol=2)
    fig.tight_layout()
    return fig


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], epilog=__doc__.split("\n\n", 2)[2],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--w", type=float, required=True, help="polydispersity: 2 or 3")
    ap.add_argument("--figure", choices=FIGURES + ["all"], default="all")
    ap.add_argument("--table", default="docs/results/simple_shear_sweep.csv")
    ap.add_argument("--fit", default="docs/results/simple_shear_fit.json")
    ap.add_argument("--out", default="docs/results/figures")
    args = ap.parse_args()
    with open(args.fit) as f:
        cuts = json.load(f)["cuts"]
    t = read_table(args.table, args.w, cuts)
    fits = Fits(args.fit, t["variant"])
    if fits.default_C not in fits.params:
        raise SystemExit(f"{args.fit} has no {fits.default_C} fit for {t['variant']}")
    os.makedirs(args.out, exist_ok=True)
    for name in FIGURES if args.figure == "all" else [args.figure]:
        path = os.path.join(args.out, f"simple_shear_w{args.w:g}_{name}.png")
        figure(name, t, fits, args.w).savefig(path, dpi=110)
        print(path)


if __name__ == "__main__":
    main()
