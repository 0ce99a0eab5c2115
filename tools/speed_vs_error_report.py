#!/usr/bin/python3
"""Speed against error: tables and plots from the runs of bench/speed_vs_error.

usage: tools/speed_vs_error_report.py RUN_DIR DOCS_DIR [BUILD_DIR]
Writes DOCS_DIR/speed_vs_error.md and DOCS_DIR/speed_vs_error_{mu,phi,C}.png; the split-bottom
table comes from the runs of bench/split_bottom_dt in RUN_DIR/../split_bottom_dt, if there.
       tools/speed_vs_error_report.py --split-bottom DIR   prints that table alone.

Error of a quantity q against a reference: |q - q_ref|, shown beside the combined standard
error sqrt(err^2 + err_ref^2) of the two block averages, so that an error below it reads
"not resolved: smaller than the statistical error". Cost: wall seconds of the shear phase
and particle-steps (exact).
"""
import math
import os
import re
import subprocess
import sys
import tomllib

import h5py
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

if len(sys.argv) > 1 and sys.argv[1] in ("-h", "--help"):
    print(__doc__.strip())
    sys.exit(0)

QUANTITIES = [("mu", "mu"), ("phi", "phi"), ("C", "C")]


def load(path):
    try:
        f = h5py.File(path, "r")
    except OSError:  # a run still writing, or one that failed before its first flush
        return None
    with f:
        if "steady" not in f:
            return None
        a = dict(f["steady"].attrs)
        cfg = tomllib.loads(f["config"][()].decode())
        ts = {k: f["time_series"][k][()] for k in ("strain", "mu", "volume_fraction", "coordination")}
    a = {k: (v.decode() if isinstance(v, bytes) else float(v)) for k, v in a.items()}
    a["N"] = int(cfg["particles"]["count"])
    a["dt_over_tc"] = float(cfg["derived"]["dt_over_tc_mean_pair"])
    a["skin"] = float(cfg["neighbor"]["skin_over_diameter"])
    a["particle_steps"] = a["N"] * a["shear_steps"]
    a["series"] = ts
    return a


def runs(run_dir):
    out = {}
    for name in sorted(os.listdir(run_dir)):
        if name.endswith(".h5"):
            r = load(os.path.join(run_dir, name))
            if r is not None:
                out[name[:-3]] = r
    return out


def err_vs(r, ref, q):
    return abs(r[q] - ref[q]), math.hypot(r[q + "_err"], ref[q + "_err"])


def knob_table(title, rows, ref_name, R, knob_label, knob_of):
    if ref_name not in R:
        return [f"### {title}", "", f"(reference `{ref_name}` not run yet)", ""]
    ref = R[ref_name]
    lines = [f"### {title}", "",
             f"Reference: `{ref_name}` (mu = {ref['mu']:.4f} +- {ref['mu_err']:.4f}, "
             f"phi = {ref['phi']:.5f} +- {ref['phi_err']:.5f}, C = {ref['C']:.3f} +- {ref['C_err']:.3f}).", "",
             f"| {knob_label} | mu | |Δmu| (σ) | phi | |Δphi| (σ) | C | |ΔC| (σ) | wall s | Mparticle-steps |",
             "|---|---|---|---|---|---|---|---|---|"]
    for name in rows:
        if name not in R:
            continue
        r = R[name]
        cells = [knob_of(r)]
        for q, _ in QUANTITIES:
            d, s = err_vs(r, ref, q)
            cells += [f"{r[q]:.4f}", "—" if name == ref_name else f"{d:.4f} ({s:.4f})"]
        cells += [f"{r['shear_seconds']:.0f}", f"{r['particle_steps'] / 1e6:.0f}"]
        lines.append("| " + " | ".join(cells) + " |")
    return lines + [""]


def averaging_table(r):
    """Window length and start from one long series: mean of mu over [s0, s0 + W]."""
    s, mu = r["series"]["strain"], r["series"]["mu"]
    full = (s >= 1.0)
    ref = mu[full].mean()
    lines = ["### Averaging strain and transient (from the t_c/100 run's time series)", "",
             f"Reference: mean of mu over strain [1, {s[-1]:.1f}] = {ref:.4f}. "
             "Each cell: mean over the window minus the reference; in brackets its block standard error.", "",
             "| start strain \\ window | 0.25 | 0.5 | 1 | 2 |", "|---|---|---|---|---|"]
    for s0 in (0.1, 0.25, 0.5, 1.0):
        cells = [f"{s0}"]
        for W in (0.25, 0.5, 1.0, 2.0):
            sel = (s >= s0) & (s < s0 + W)
            if sel.sum() < 8 or s0 + W > s[-1] + 1e-9:
                cells.append("—")
                continue
            x = mu[sel]
            nb = 8  # 8 blocks: standard error of correlated samples
            blocks = np.array_split(x, nb)
            se = np.std([b.mean() for b in blocks], ddof=1) / math.sqrt(nb)
            cells.append(f"{x.mean() - ref:+.4f} ({se:.4f})")
        lines.append("| " + " | ".join(cells) + " |")
    return lines + [""]


def collision_table(build_dir):
    exe = os.path.join(build_dir, "tests", "test_contact_laws")
    if not os.path.exists(exe):
        return ["(build tests/test_contact_laws to include the collision table)", ""]
    out = subprocess.run([exe, "--gtest_filter=*RestitutionAndDurationConverge*"], capture_output=True, text=True,
                         env=dict(os.environ, OMP_NUM_THREADS="1")).stdout
    lines = ["### Two-particle collision (tests/test_contact_laws, worst of 8 contact phases)", "",
             "| e | t_c/dt | rel. error of e | rel. error of t_c |", "|---|---|---|---|"]
    for m in re.finditer(r"e=([\d.]+)\] t_c/dt =\s*(\d+)\s+max rel. error: e ([\d.e+-]+)\s+t_c ([\d.e+-]+)", out):
        lines.append(f"| {m.group(1)} | {m.group(2)} | {m.group(3)} | {m.group(4)} |")
    return lines + [""]


def plot(R, groups, docs):
    for q, label in QUANTITIES:
        fig, ax = plt.subplots(figsize=(5.5, 4))
        for title, names, ref_name, marker in groups:
            xs, ys, es, labels = [], [], [], []
            for n in names:
                if n in R and n != ref_name and ref_name in R:
                    d, s = err_vs(R[n], R[ref_name], q)
                    xs.append(R[n]["particle_steps"] / 1e6)
                    ys.append(max(d, 1e-6))
                    es.append(s)
                    labels.append(n)
            if not xs:
                continue
            ax.errorbar(xs, ys, yerr=None, marker=marker, ls="-", label=title)
            ax.plot(xs, es, marker=marker, ls=":", color="grey", alpha=0.6)
            for x, y, l in zip(xs, ys, labels):
                ax.annotate(l.split("_", 1)[1], (x, y), fontsize=7, xytext=(3, 3), textcoords="offset points")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("cost (million particle-steps)")
        ax.set_ylabel(f"|{label} - {label}_ref|  (dotted: statistical error)")
        ax.set_title(f"simple shear I = 0.01, p* = 0.01: error of {label}")
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(os.path.join(docs, f"speed_vs_error_{q}.png"), dpi=110)
        plt.close(fig)


def cluster_estimate(R):
    """Core-hours for the paper's range from the measured cost per particle-step."""
    base = R.get("dt_0.02")
    if base is None:
        return []
    # The least-contended run on this shared machine is the best estimate of one core's cost.
    sec_per_ps = min(r["shear_seconds"] / r["particle_steps"] for r in R.values() if r["N"] >= 2048)
    with h5py.File(base["path"], "r") as f:
        cfg = tomllib.loads(f["config"][()].decode())
    dtv = cfg["derived"]["dt"]
    rates = [1e-4, 3e-4, 1e-3, 3e-3, 1e-2, 3e-2, 0.1, 0.3, 1.0]
    pstars = [0.0025, 0.005, 0.01, 0.02, 0.05, 0.1]
    strain, N = 4.0, 4096
    total = 0.0
    slow = 0.0
    for g in rates:
        for ps in pstars:
            steps = strain / (g * dtv)
            sec = steps * N * sec_per_ps
            total += sec
            if g == rates[0]:
                slow += sec
    total *= 2  # w = 2 and w = 3
    slow *= 2
    return ["### Cost of the paper-range sweep", "",
            f"Measured {sec_per_ps * 1e9:.0f} ns per particle-step on one core (the fastest of these runs; "
            "the benchmark gives ~55 ns on SS4096, docs/performance.md, so this is an upper bound; "
            f"dt = {dtv:.3g} in the scene's units). A run of strain 4 at shear rate gamma_dot needs "
            f"4 / (gamma_dot dt) steps. The grid gamma_dot in {rates} x p* in {pstars} x w in (2, 3), "
            f"N = 4096, strain 4: **{total / 3600:.0f} core-hours**, of which {slow / 3600:.0f} are the "
            "gamma_dot = 1e-4 runs (each one " + f"{slow / 3600 / 12:.0f} core-hours; on 2 ranks about half "
            "the wall time). Quasi-static points dominate: halving the strain there, or using N = 2048 "
            "(see the size table), halves their cost.", ""]


def combined_reference_summary(R):
    """Whether the per-knob references agree with the combined one, in units of the combined error."""
    ref = R.get("N_8192_dt_0.01")
    if ref is None:
        return []
    parts, worst = [], 0.0
    for name, label in (("dt_0.01", "N = 4096 at t_c/100 (time-step reference)"),
                        ("N_8192", "N = 8192 at t_c/50 (size reference)")):
        if name not in R:
            continue
        ratios = []
        for q, _ in QUANTITIES:
            d, s = err_vs(R[name], ref, q)
            ratios.append(f"{q} {d / s:.1f}σ")
            worst = max(worst, d / s)
        parts.append(f"{label}: " + ", ".join(ratios))
    verdict = ("agree with it within their combined errors (all below 2σ): using a separate reference per knob "
               "is valid" if worst < 2 else "differ from it by more than 2σ somewhere: the per-knob references "
               "carry an error of the other knob")
    return ["The per-knob references against one run with both the smallest dt and the largest N. " +
            "; ".join(parts) + f". They {verdict}.", ""]


def split_bottom_rows(sb_dir):
    """R_c and W of the coarse split-bottom cell at each dt (bench/split_bottom_dt), with costs."""
    lines = ["| dt/t_c | seed | dt (s) | R_c surface (mm) | W surface (mm) | R_c mid (mm) | W mid (mm) | "
             "fill steps | rotation steps | fill + rotation wall s |", "|---|---|---|---|---|---|---|---|---|---|"]
    names = sorted((n for n in os.listdir(sb_dir) if n.endswith(".h5")),
                   key=lambda n: (float(n.split("_")[1].removesuffix(".h5")), n))
    for name in names:
        try:
            with h5py.File(os.path.join(sb_dir, name), "r") as f:
                a = dict(f["split_bottom"].attrs)
                cfg = tomllib.loads(f["config"][()].decode())
        except (OSError, KeyError):  # still running
            continue
        d = cfg["derived"]
        mm = lambda k: f"{1e3 * a[k]:.1f} ± {1e3 * a[k + '_err']:.1f}"
        lines.append(f"| 1/{1 / d['dt_over_tc_mean_pair']:.0f} | {cfg['scene'].get('seed', 1)} | {d['dt']:.3g} | "
                     f"{mm('surface_centre')} | {mm('surface_width')} | {mm('mid_centre')} | {mm('mid_width')} | "
                     f"{int(a['fill_steps'])} | {int(a['rotation_steps'])} | "
                     f"{a['fill_seconds']:.0f} + {a['rotation_seconds']:.0f} |")
    return lines


def split_bottom_runs(sb_dir):
    out = []
    for name in os.listdir(sb_dir):
        if not name.endswith(".h5"):
            continue
        try:
            with h5py.File(os.path.join(sb_dir, name), "r") as f:
                a = dict(f["split_bottom"].attrs)
                cfg = tomllib.loads(f["config"][()].decode())
        except (OSError, KeyError):
            continue
        out.append((cfg["derived"]["dt_over_tc_mean_pair"], cfg["scene"].get("seed", 1), a))
    return out


def split_bottom_summary(sb_dir):
    """Largest change of R_c and W with dt (seed 1, against its smallest dt) and between seeds at one dt."""
    runs = split_bottom_runs(sb_dir)
    keys = ("surface_centre", "surface_width", "mid_centre", "mid_width")
    seed1 = sorted((r for r in runs if r[1] == 1), key=lambda r: r[0])
    if len(seed1) < 2:
        return []
    ref = seed1[0]
    dt_change = {k: max(abs(r[2][k] - ref[2][k]) for r in seed1[1:]) for k in keys}
    line = (f"Against the smallest dt (t_c/{1 / ref[0]:.0f}, seed 1), the larger ones move R_c by at most "
            f"{1e3 * dt_change['surface_centre']:.1f} mm at the surface and {1e3 * dt_change['mid_centre']:.1f} mm "
            f"at mid-height, W by {1e3 * dt_change['surface_width']:.1f} and {1e3 * dt_change['mid_width']:.1f} mm")
    others = [r for r in runs if r[1] != 1]
    for dt, seed, a in others:
        same = [r for r in seed1 if abs(r[0] - dt) < 1e-12]
        if same:
            b = same[0][2]
            line += (f"; another seed at t_c/{1 / dt:.0f} moves them by {1e3 * abs(a['surface_centre'] - b['surface_centre']):.1f}, "
                     f"{1e3 * abs(a['mid_centre'] - b['mid_centre']):.1f}, {1e3 * abs(a['surface_width'] - b['surface_width']):.1f} "
                     f"and {1e3 * abs(a['mid_width'] - b['mid_width']):.1f} mm (run-to-run scatter of this short run, "
                     "beyond the fit errors)")
    return [line + ".", ""]


def split_bottom_section(sb_dir):
    if not os.path.isdir(sb_dir):
        return []
    return ["### Split bottom: time step (coarse cell)", "",
            "`bench/split_bottom_dt` (called by `bench/speed_vs_error`): `cases/split_bottom/coarse.toml`, 1 s of "
            "rotation, fields averaged over 0.4-1 s (as `tests/split_bottom_band.sh`); band centre R_c and width W "
            "of the erf fit at the surface and at mid-height, errors from the fit. The default dt is t_c/26 (the "
            "dashpot limit 0.2 m_eff/gamma_n at e = 0.469); t_c/20 needs `time.allow_large_dt`. A second seed at "
            "the default dt shows the run-to-run scatter; wall times noisy (shared machine).", ""] + \
        split_bottom_rows(sb_dir) + [""] + split_bottom_summary(sb_dir)


def main():
    if sys.argv[1] == "--split-bottom":
        print("\n".join(split_bottom_rows(sys.argv[2])))
        return
    run_dir, docs = sys.argv[1], sys.argv[2]
    build_dir = sys.argv[3] if len(sys.argv) > 3 else os.path.join(os.path.dirname(__file__), "..", "build")
    R = runs(run_dir)
    for n in R:
        R[n]["path"] = os.path.join(run_dir, n + ".h5")
    md = ["# Speed against error (simple shear; the split-bottom time step at the end)", "",
          "Regenerate: `bench/speed_vs_error` (runs, resumable, ~1.5 core-hours on the project VM) which ends by calling "
          "`tools/speed_vs_error_report.py bench/out/speed_vs_error docs`. Base point: the default scene "
          "(`cases/simple_shear/default.toml`: N = 4096, w = 2, I = 0.01, p* = 0.01, dt = t_c/50, strain 4, "
          "steady window strain 1-4). Particle-steps are the exact cost; wall times vary with the machine. σ: combined block standard error of the two "
          "runs compared; an error below σ is not resolved.", ""]
    md += knob_table("Time step", ["dt_0.1", "dt_0.05", "dt_0.02", "dt_0.01"], "dt_0.01", R, "dt/t_c",
                     lambda r: f"1/{1 / r['dt_over_tc']:.0f}")
    md += knob_table("System size", ["N_512", "N_1024", "N_2048", "dt_0.02", "N_8192"], "N_8192", R, "N",
                     lambda r: f"{r['N']}")
    md += knob_table("Combined reference: the separate references against N = 8192 at t_c/100",
                     ["dt_0.01", "N_8192", "N_8192_dt_0.01"], "N_8192_dt_0.01", R, "run",
                     lambda r: f"N = {r['N']}, t_c/{1 / r['dt_over_tc']:.0f}")
    md += combined_reference_summary(R)
    md += knob_table("Neighbour skin (speed only: the physics must agree within σ)",
                     ["skin_0.05", "dt_0.02", "skin_0.2", "skin_0.4"], "dt_0.02", R, "skin/d",
                     lambda r: f"{r['skin']}")
    for pt in ["0.1_p_0.01", "0.01_p_0.0025", "0.01_p_0.1", "0.001_p_0.01"]:
        md += knob_table(f"Time step at I = {pt.split('_p_')[0]}, p* = {pt.split('_p_')[1]} (N = 2048)",
                         [f"I_{pt}_dt_0.05", f"I_{pt}_dt_0.02"], f"I_{pt}_dt_0.02", R, "dt/t_c",
                         lambda r: f"1/{1 / r['dt_over_tc']:.0f}")
    if "dt_0.01" in R:
        md += averaging_table(R["dt_0.01"])
    md += collision_table(build_dir)
    md += cluster_estimate(R)
    md += split_bottom_section(os.path.join(os.path.dirname(os.path.abspath(run_dir)), "split_bottom_dt"))
    plot(R, [("time step", ["dt_0.1", "dt_0.05", "dt_0.02"], "dt_0.01", "o"),
             ("system size", ["N_512", "N_1024", "N_2048", "dt_0.02"], "N_8192", "s")], docs)
    md += ["Plots: `docs/speed_vs_error_mu.png`, `docs/speed_vs_error_phi.png`, `docs/speed_vs_error_C.png` "
           "(error against cost; dotted: the statistical error of the difference).", ""]
    with open(os.path.join(docs, "speed_vs_error.md"), "w") as f:
        f.write("\n".join(md))
    print("\n".join(md))


if __name__ == "__main__":
    main()
