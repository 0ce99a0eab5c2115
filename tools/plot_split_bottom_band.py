#!/usr/bin/python3
"""Plots omega(r, z)/Omega of a split-bottom run with the fitted band centre R_c(z) +- W(z).

    tools/plot_split_bottom_band.py RUN.h5 OUT.png
"""
import sys
from math import erf

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

if len(sys.argv) > 1 and sys.argv[1] in ("-h", "--help"):
    print(__doc__.strip())
    sys.exit(0)

run, out = sys.argv[1], sys.argv[2]
with h5py.File(run, "r") as f:
    g = f["split_bottom"]
    r, z = g["grid/r"][:], g["grid/z"][:]
    w = g["fields/omega_over_Omega"][:].reshape(len(z), len(r))
    n = g["fields/count"][:].reshape(len(z), len(r))
    bz, rc, rce, wd = (g["band/" + k][:] for k in ("z", "centre", "centre_err", "width"))
    ok = g["band/fit_ok"][:] > 0
    a = g.attrs
    ri, rs, ro = a["inner_radius"], a["split_radius"], a["outer_radius"]
w = np.where(n >= 0.5, w, np.nan)
fig, ax = plt.subplots(1, 2, figsize=(11, 4))
m = ax[0].pcolormesh(r * 1e3, z * 1e3, w, vmin=0, vmax=1, shading="auto", cmap="viridis")
fig.colorbar(m, ax=ax[0], label=r"$\omega/\Omega$")
ax[0].errorbar(rc[ok] * 1e3, bz[ok] * 1e3, xerr=wd[ok] * 1e3, fmt="w.", capsize=2, label=r"$R_c \pm W$")
for x, name in ((ri, "$R_i$"), (rs, "$R_s$"), (ro, "$R_o$")):
    ax[0].axvline(x * 1e3, color="k", lw=0.8, ls="--")
ax[0].set(xlabel="r (mm)", ylabel="z (mm)", title="angular velocity (CG, time and angle averaged)")
ax[0].legend(loc="upper right")
for k in range(0, len(z), max(1, len(z) // 4)):
    (dots,) = ax[1].plot(r * 1e3, w[k], "o", ms=3, label=f"z = {z[k]*1e3:.0f} mm")
    if ok[k]:
        rr = np.linspace(r[0], r[-1], 200)
        ax[1].plot(rr * 1e3, [0.5 + 0.5 * erf((x - rc[k]) / wd[k]) for x in rr], "-", lw=0.8,
                   color=dots.get_color())
ax[1].set(xlabel="r (mm)", ylabel=r"$\omega/\Omega$", title=r"fits $\frac{1}{2}+\frac{1}{2}\,\mathrm{erf}((r-R_c)/W)$")
ax[1].legend(fontsize=8)
fig.tight_layout()
fig.savefig(out, dpi=120)
print("wrote", out)
