#!/usr/bin/python3
"""Figures of the default simple-shear sweep (N = 2048) and its fits (docs/sweeps.md):
    /usr/bin/python3 tools/plot_simple_shear_sweep.py \
        [docs/results/simple_shear_sweep_default.csv] [docs/results/simple_shear_fit_default.json] [docs/figures]
writes simple_shear_phi_vs_I.png, _phi_vs_pstar.png, _mu_vs_I.png, _normalised.png, _C_vs_I.png.
The model formulas repeat sweeps/rheology_fit.cpp (names and parameter order as in the JSON)."""
import csv
import json
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

if len(sys.argv) > 1 and sys.argv[1] in ("-h", "--help"):
    print(__doc__.strip())
    sys.exit(0)

table_path = sys.argv[1] if len(sys.argv) > 1 else "docs/results/simple_shear_sweep_default.csv"
fit_path = sys.argv[2] if len(sys.argv) > 2 else "docs/results/simple_shear_fit_default.json"
out_dir = sys.argv[3] if len(sys.argv) > 3 else "docs/figures"


def soft(ps, ps_c, alpha):
    return 1 + (ps / ps_c) ** alpha


MODELS = {
    "mu_classical": lambda I, ps, p: p["mu0"] + (p["mu_inf"] - p["mu0"]) / (1 + p["I0"] / I),
    "mu_soft": lambda I, ps, p: p["mu0"] * (1 + (p["mu_inf"] / p["mu0"] - 1) / (1 + p["I_mu"] / I))
    * (1 - np.sqrt(ps / p["p_star_mu"])),
    "phi_soft": lambda I, ps, p: p["phi0"] * (1 - I / p["I_phi"]) * (1 + ps / p["p_star_phi"]),
    "published": lambda I, ps, p: p["C0"] * (1 - I / p["I_C"]) * soft(ps, p["p_star_C"], p["alpha"]),
    "power": lambda I, ps, p: p["C0"] * (1 - (I / p["I_C"]) ** p["beta"]) * soft(ps, p["p_star_C"], p["alpha"]),
    "sqrt": lambda I, ps, p: p["C0"] * (1 - np.sqrt(I / p["I_C"])) * soft(ps, p["p_star_C"], p["alpha"]),
    "exp": lambda I, ps, p: p["C0"] * np.exp(-(I / p["I_C"]) ** p["beta"]) * soft(ps, p["p_star_C"], p["alpha"]),
    "additive": lambda I, ps, p: p["C0"] * (1 + (ps / p["p_star_C"]) ** p["alpha"] - (I / p["I_C"]) ** p["beta"]),
    "jamming": lambda I, ps, p: p["C_J"] + p["A"] * np.sqrt(ps) - p["B"] * I ** p["beta"] * ps ** p["gamma"],
    "jamming4": lambda I, ps, p: p["C_J"] + p["A"] * np.sqrt(ps) - p["B"] * I ** p["beta"],
}


def model_function(name):
    for prefix in ("C_no_rattlers_", "C_"):
        if name.startswith(prefix):
            return MODELS[name[len(prefix):]]
    return MODELS[name]


def read_table(path):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    cols = {k: np.array([float(r[k]) for r in rows]) for k in rows[0] if k not in ("variant", "name")}
    cols["variant"] = np.array([r["variant"] for r in rows])
    return cols


t = read_table(table_path)
with open(fit_path) as f:
    fits_json = json.load(f)
fits = {(x["variant"], x["model"]): {k: v["value"] for k, v in x["parameters"].items()} for x in fits_json["fits"]}
default_C = fits_json["default_C_model"]
variants = sorted(set(t["variant"]))
markers = {"w2": "o", "w3": "s"}
p_values = sorted(set(np.round(t["p_star_target"], 6)))
cmap = plt.get_cmap("viridis")
colour = {p: cmap(i / max(1, len(p_values) - 1)) for i, p in enumerate(p_values)}
I_line = np.logspace(np.log10(min(t["I"]) / 1.5), np.log10(min(0.5, max(t["I"]) * 1.3)), 100)


def curve(variant, model, I, ps):
    p = fits.get((variant, model))
    return None if p is None else model_function(model)(I, ps, p)


def scatter_vs_I(ax, quantity, err, model, dashed_model=None):
    for v in variants:
        for ps in p_values:
            sel = (t["variant"] == v) & (np.round(t["p_star_target"], 6) == ps)
            if not sel.any():
                continue
            ax.errorbar(t["I"][sel], t[quantity][sel], yerr=t[err][sel], fmt=markers.get(v, "^"), color=colour[ps],
                        mfc="none" if v != "w2" else colour[ps], label=f"{v}, p* = {ps:g}")
            ps_mean = np.mean(t["p_star"][sel])
            y = curve(v, model, I_line, ps_mean)
            if y is not None:
                ax.plot(I_line, y, "-" if v == "w2" else ":", color=colour[ps])
            if dashed_model:
                y = curve(v, dashed_model, I_line, ps_mean)
                if y is not None:
                    ax.plot(I_line, y, "--", color=colour[ps], alpha=0.6)
    ax.set_xscale("log")
    ax.set_xlabel("inertial number I")


def save(fig, name):
    fig.tight_layout()
    fig.savefig(f"{out_dir}/{name}", dpi=120)
    plt.close(fig)


fig, ax = plt.subplots(figsize=(6.4, 4.8))
scatter_vs_I(ax, "phi", "phi_err", "phi_soft")
ax.set_ylabel("volume fraction φ")
ax.set_title("φ(I, p*): data and fit φ0 (1 − I/I_φ)(1 + p*/p*_φ)\n(w2 solid, w3 dotted; open symbols w3)", fontsize=9)
ax.legend(fontsize=7, ncol=2)
save(fig, "simple_shear_phi_vs_I.png")

fig, ax = plt.subplots(figsize=(6.4, 4.8))
I_values = sorted(set(np.round(t["I_target"], 6)))
ci = {I: plt.get_cmap("plasma")(k / max(1, len(I_values) - 1)) for k, I in enumerate(I_values)}
ps_line = np.linspace(0, max(t["p_star"]) * 1.1, 50)
for v in variants:
    for I in I_values:
        sel = (t["variant"] == v) & (np.round(t["I_target"], 6) == I)
        if not sel.any():
            continue
        ax.errorbar(t["p_star"][sel], t["phi"][sel], yerr=t["phi_err"][sel], fmt=markers.get(v, "^"), color=ci[I],
                    mfc="none" if v != "w2" else ci[I], label=f"{v}, I = {I:g}")
        y = curve(v, "phi_soft", np.mean(t["I"][sel]), ps_line)
        if y is not None:
            ax.plot(ps_line, y, "-" if v == "w2" else ":", color=ci[I])
ax.set_xlabel("softness p*")
ax.set_ylabel("volume fraction φ")
ax.legend(fontsize=7, ncol=2)
save(fig, "simple_shear_phi_vs_pstar.png")

fig, ax = plt.subplots(figsize=(6.4, 4.8))
scatter_vs_I(ax, "mu", "mu_err", "mu_soft", dashed_model="mu_classical")
ax.set_ylabel("macroscopic friction μ = τ/p")
ax.set_title("μ(I, p*): soft-particle fit (solid/dotted), classical μ(I) (dashed)", fontsize=9)
ax.legend(fontsize=7, ncol=2)
save(fig, "simple_shear_mu_vs_I.png")

fig, ax = plt.subplots(figsize=(6.4, 4.8))
scatter_vs_I(ax, "C", "C_err", default_C, dashed_model="C_published")
ax.set_ylabel("coordination number C")
ax.set_title(f"C(I, p*): {default_C} (solid/dotted), published form (dashed)", fontsize=9)
ax.legend(fontsize=7, ncol=2)
save(fig, "simple_shear_C_vs_I.png")

panels = [("mu", "mu_soft"), ("phi", "phi_soft"), ("C", "C_published"), ("C", default_C)]
fig, axes = plt.subplots(2, 2, figsize=(9, 7), sharex=True)
for ax, (q, model) in zip(axes.flat, panels):
    for band, alpha in ((0.05, 0.08), (0.03, 0.12), (0.02, 0.18)):
        ax.axhspan(1 - band, 1 + band, color="grey", alpha=alpha, lw=0)
    ax.axhline(1, color="k", lw=0.8)
    worst = 0
    for v in variants:
        for ps in p_values:
            sel = (t["variant"] == v) & (np.round(t["p_star_target"], 6) == ps) & (t["I"] < 0.5) & (t["p_star"] < 0.1)
            m = curve(v, model, t["I"][sel], t["p_star"][sel])
            if m is None or not sel.any():
                continue
            ratio = t[q][sel] / m
            worst = max(worst, np.max(np.abs(ratio - 1)))
            ax.errorbar(t["I"][sel], ratio, yerr=t[q + "_err"][sel] / m, fmt=markers.get(v, "^"), color=colour[ps],
                        mfc="none" if v != "w2" else colour[ps])
    ax.set_xscale("log")
    ax.set_title(f"{q} / {model}  (max |dev| {100 * worst:.1f} %; bands ±2/3/5 %)", fontsize=9)
    ax.set_ylabel(f"{q} / model")
for ax in axes[1]:
    ax.set_xlabel("inertial number I")
save(fig, "simple_shear_normalised.png")
print(f"figures written to {out_dir}/simple_shear_*.png")
