#!/usr/bin/python3
"""Markdown summary of one split-bottom run: the band fit R_c(z), W(z) with fit errors and the
band-centre local rheology at every height, the surface and mid-height rows, filling and cost.

    tools/split_bottom_band_report.py RUN.h5
"""
import sys

import h5py

if len(sys.argv) > 1 and sys.argv[1] in ("-h", "--help"):
    print(__doc__.strip())
    sys.exit(0)


def main():
    with h5py.File(sys.argv[1], "r") as f:
        g = f["split_bottom"]
        a = dict(g.attrs)
        band = {k: g["band/" + k][:] for k in ("z", "centre", "centre_err", "width", "width_err", "fit_ok")}
        local = {k: g["band_centre/" + k][:] for k in ("I", "p_star", "phi", "mu", "C", "cells")}
    mark = {round(a["surface_z"], 9): " (surface)", round(a["mid_z"], 9): " (mid-height)"}
    print(f"N = {int(a['grains'])} grains + {int(a['wall_particles'])} wall particles ({int(a['final_count'])} at the end); "
          f"target H = {a['target_height'] * 1e3:.1f} mm, settled H = 2<z> = {a['settled_height'] * 1e3:.2f} mm; "
          f"{int(a['samples'])} field samples\n")
    print("| z (mm) | R_c (mm) | W (mm) | I | p* | φ | μ | C | nodes |")
    print("|---|---|---|---|---|---|---|---|---|")
    for k, z in enumerate(band["z"]):
        fit = (f"{band['centre'][k] * 1e3:.1f} ± {band['centre_err'][k] * 1e3:.1f} | "
               f"{band['width'][k] * 1e3:.1f} ± {band['width_err'][k] * 1e3:.1f}") if band["fit_ok"][k] else "no fit | no fit"
        print(f"| {z * 1e3:.1f}{mark.get(round(z, 9), '')} | {fit} | {local['I'][k]:.4f} | {local['p_star'][k]:.2e} | "
              f"{local['phi'][k]:.3f} | {local['mu'][k]:.3f} | {local['C'][k]:.2f} | {int(local['cells'][k])} |")
    n_all = a["grains"] + a["wall_particles"]
    print(f"\nfill: {int(a['fill_steps'])} steps in {a['fill_seconds']:.0f} s; rotation: {int(a['rotation_steps'])} steps in "
          f"{a['rotation_seconds']:.0f} s = {a['rotation_steps'] / a['rotation_seconds']:.1f} steps/s, "
          f"{a['particle_steps_per_second']:.3g} particle-steps/s ({int(n_all)} particles)")


if __name__ == "__main__":
    main()
