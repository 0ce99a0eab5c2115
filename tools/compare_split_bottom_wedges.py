#!/usr/bin/python3
"""Compares split-bottom runs of two (or more) wedge angles, several seeds each: band centre R_c,
width W and band-centre phi, mu, I, p*, C at each height, as mean +- standard error over the
seeds (the realisation spread, not the fit errors), and the difference between the groups.

    tools/compare_split_bottom_wedges.py 30:a.h5,b.h5 90:c.h5,d.h5 [--csv OUT.csv] [--plot OUT.png]

Prints a markdown table per group and one of the differences (last group minus first).
"""
import argparse
import sys

import h5py
import numpy as np

BAND = ("centre", "width")
LOCAL = ("phi", "mu", "I", "p_star", "C")


def read_run(path):
    with h5py.File(path, "r") as f:
        g = f["split_bottom"]
        run = {"z": g["band/z"][:], "ok": g["band/fit_ok"][:] > 0, "attrs": dict(g.attrs)}
        for k in BAND:
            run[k] = g["band/" + k][:]
            run[k + "_err"] = g["band/" + k + "_err"][:]
        for k in LOCAL:
            run[k] = g["band_centre/" + k][:]
    return run


def mean_and_error(values):
    """Mean over seeds and its standard error (std / sqrt(n), n - 1 in the std)."""
    v = np.asarray(values, dtype=float)
    n = v.shape[0]
    err = v.std(axis=0, ddof=1) / np.sqrt(n) if n > 1 else np.full(v.shape[1:], np.nan)
    return v.mean(axis=0), err


def summarise(runs):
    z = runs[0]["z"]
    for r in runs:
        if not np.allclose(r["z"], z):
            sys.exit("runs have different height grids")
    out = {"z": z, "n": len(runs)}
    for k in BAND + LOCAL:
        vals = [np.where(r["ok"], r[k], np.nan) if k in BAND else r[k] for r in runs]
        out[k] = mean_and_error(vals)
        out[k + "_seeds"] = vals
    for k in BAND:
        out[k + "_fit_err"] = np.mean([r[k + "_err"] for r in runs], axis=0)
    for a in ("settled_height", "grains", "wall_particles", "particle_steps_per_second", "samples"):
        out[a] = [r["attrs"][a] for r in runs]
    return out


def fmt(m, e, scale=1.0, digits=1):
    if np.isnan(e):
        return f"{m * scale:.{digits}f}"
    return f"{m * scale:.{digits}f} ± {e * scale:.{digits}f}"


def plot(groups, out):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(9, 4), sharey=True)
    for label, s in groups:
        for a, q, name in ((ax[0], "centre", "$R_c$"), (ax[1], "width", "$W$")):
            m, e = s[q]
            a.errorbar(m * 1e3, s["z"] * 1e3, xerr=np.nan_to_num(e) * 1e3, fmt="o-", ms=4, capsize=2,
                       label=f"{label}{'°' if label.isdigit() else ''} ({s['n']} seed{'s' if s['n'] > 1 else ''})")
            a.set(xlabel=name + " (mm)")
    ax[0].set(ylabel="z (mm)", title="band centre")
    ax[1].set(title="band width")
    ax[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    print("wrote", out)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("groups", nargs="+", help="LABEL:RUN.h5,RUN.h5,...")
    ap.add_argument("--csv")
    ap.add_argument("--plot", help="PNG of R_c(z) and W(z) per group, seed-spread error bars")
    args = ap.parse_args()
    groups = []
    for g in args.groups:
        label, files = g.split(":", 1)
        groups.append((label, summarise([read_run(p) for p in files.split(",")])))
    rows = []
    for label, s in groups:
        print(f"\n### {label}: {s['n']} seeds; settled H = 2<z> (mm): "
              + ", ".join(f"{h * 1e3:.2f}" for h in s["settled_height"])
              + f"; grains {', '.join(str(int(n)) for n in s['grains'])}; wall particles "
              + ", ".join(str(int(n)) for n in s["wall_particles"]) + "\n")
        print("| z (mm) | R_c (mm) | W (mm) | fit err R_c / W | φ | μ | I | p* | C |")
        print("|---|---|---|---|---|---|---|---|---|")
        for k, z in enumerate(s["z"]):
            c, w = s["centre"], s["width"]
            print(f"| {z * 1e3:.1f} | {fmt(c[0][k], c[1][k], 1e3)} | {fmt(w[0][k], w[1][k], 1e3)} | "
                  f"{s['centre_fit_err'][k] * 1e3:.1f} / {s['width_fit_err'][k] * 1e3:.1f} | "
                  f"{fmt(s['phi'][0][k], s['phi'][1][k], 1, 3)} | {fmt(s['mu'][0][k], s['mu'][1][k], 1, 3)} | "
                  f"{fmt(s['I'][0][k], s['I'][1][k], 1, 3)} | {fmt(s['p_star'][0][k], s['p_star'][1][k], 1e3, 2)}e-3 | "
                  f"{fmt(s['C'][0][k], s['C'][1][k], 1, 2)} |")
            rows.append([label, z] + [s[q][i][k] for q in BAND + LOCAL for i in (0, 1)])
    if len(groups) >= 2:
        (la, a), (lb, b) = groups[0], groups[-1]
        print(f"\n### {lb} minus {la} (error: the two standard errors in quadrature)\n")
        print("| z (mm) | ΔR_c (mm) | ΔW (mm) | Δφ | Δμ | ΔI |")
        print("|---|---|---|---|---|---|")
        for k, z in enumerate(a["z"]):
            cells = []
            for q, scale, digits in (("centre", 1e3, 1), ("width", 1e3, 1), ("phi", 1, 3), ("mu", 1, 3), ("I", 1, 3)):
                d = b[q][0][k] - a[q][0][k]
                e = np.hypot(a[q][1][k], b[q][1][k])
                cells.append(fmt(d, e, scale, digits))
            print(f"| {z * 1e3:.1f} | " + " | ".join(cells) + " |")
    if args.plot:
        plot(groups, args.plot)
    if args.csv:
        head = ["group", "z"] + [f"{q}{s}" for q in BAND + LOCAL for s in ("", "_err")]
        with open(args.csv, "w") as f:
            f.write(",".join(head) + "\n")
            for r in rows:
                f.write(",".join([r[0]] + [f"{v:.6g}" for v in r[1:]]) + "\n")
        print("\nwrote", args.csv)


if __name__ == "__main__":
    main()
