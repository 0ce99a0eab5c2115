#!/usr/bin/python3
"""Read and plot coarse-grained fields from a rheodem run file (/cg/<name>/<window>).

  tools/plot_cg.py RUN.h5                       # list the CG groups and their fields
  tools/plot_cg.py RUN.h5 --cg profile_y -o profile.png \
      --fields velocity:x volume_fraction mu       # 1-D: profiles with standard errors
  tools/plot_cg.py RUN.h5 --cg map -o map.png --fields density stress:xy   # 2-D maps

A field is NAME or NAME:COMPONENT, COMPONENT one of x y z (vectors) or xx xy ... (tensors); in
rz coordinates the components are r, phi (p), z. Tensors follow the stress convention of the run
(compressive positive). For 3-D grids, --slice AXIS=VALUE picks the nearest node plane.
Debian python3-h5py, python3-numpy, python3-matplotlib.
"""
import argparse
import sys

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

COMPONENTS = {"x": 0, "y": 1, "z": 2, "r": 0, "p": 1, "phi": 1}


def read(path, name=None, window=-1):
    """Returns (attrs, coords {name: array}, fields {name: array}, errors {name: array})."""
    with h5py.File(path, "r") as f:
        if "cg" not in f:
            sys.exit(f"{path}: no /cg group (no [cg.NAME] in the run's config?)")
        if name is None:
            return sorted(f["cg"].keys()), None, None, None
        if name not in f["cg"]:
            sys.exit(f"{path}: no CG '{name}'; there are: {', '.join(sorted(f['cg'].keys()))}")
        windows = sorted(k for k in f["cg"][name].keys())
        if not windows:
            sys.exit(f"{path}: CG '{name}' has no averaged window yet")
        g = f["cg"][name][windows[window]]
        attrs = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in g.attrs.items()}
        attrs["window_name"] = windows[window]
        c = str(attrs["coordinates"])
        coords = {} if c == "0d" else {name: g[name][:] for name in c}  # in axis order
        fields, errors = {}, {}
        for k in g.keys():
            if k in coords:
                continue
            if k.endswith("_err"):
                errors[k[:-4]] = g[k][:]
            else:
                fields[k] = g[k][:]
        return attrs, coords, fields, errors


def component(array, spec, ndim_grid):
    """Select a component of a vector/tensor field stored as (grid..., components)."""
    if array.ndim == ndim_grid:
        return array
    ncomp = array.shape[-1]
    try:
        index = COMPONENTS[spec] if ncomp == 3 else 3 * COMPONENTS[spec[0]] + COMPONENTS[spec[1]]
    except (KeyError, IndexError, TypeError):
        sys.exit(f"field has {ncomp} components: name one, e.g. NAME:x (vector) or NAME:xy (tensor)")
    return array[..., index]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run")
    ap.add_argument("--cg", help="CG definition name (default: list them)")
    ap.add_argument("--window", type=int, default=-1, help="averaging window index (default: the last)")
    ap.add_argument("--fields", nargs="+", default=["velocity:x", "volume_fraction", "mu"])
    ap.add_argument("--slice", help="3-D grids: AXIS=VALUE, e.g. z=10")
    ap.add_argument("--title", default="")
    ap.add_argument("--steady", action="store_true",
                    help="1-D: overlay the run's whole-box steady values (/steady: phi, mu, I) and, for "
                         "velocity:x, the imposed profile gamma_dot (y - L_y/2)")
    ap.add_argument("-o", "--output", default="cg.png")
    a = ap.parse_args()

    if a.cg is None:
        names, *_ = read(a.run)
        print("\n".join(names))
        return
    attrs, coords, fields, errors = read(a.run, a.cg, a.window)
    names = list(coords)
    # Data are stored slowest axis first: (z, y, x) or (z, r); coords in the order of the axes.
    order = names[::-1]
    ndim = len(names)
    slice_axis = None
    if ndim == 3:
        if not a.slice:
            sys.exit("3-D grid: give --slice AXIS=VALUE")
        ax_name, value = a.slice.split("=")
        slice_axis = order.index(ax_name)
        k = int(np.argmin(np.abs(coords[ax_name] - float(value))))
        order = [n for n in order if n != ax_name]
        ndim = 2

    def pick(name):
        base, _, spec = name.partition(":")
        if base not in fields:
            sys.exit(f"no field '{base}'; there are: {', '.join(sorted(fields))}")
        v = fields[base]
        e = errors.get(base)
        if slice_axis is not None:
            v = np.take(v, k, axis=slice_axis)
            e = None if e is None else np.take(e, k, axis=slice_axis)
        v = component(v, spec or None, ndim)
        e = None if e is None else component(e, spec or None, ndim)
        return v, e

    label = (f"{attrs.get('kernel', '')} w={attrs.get('width', 0):.3g}, {int(attrs.get('samples', 0))} samples, "
             f"steps {int(attrs.get('first_step', 0))}..{int(attrs.get('last_step', 0))}")
    n = len(a.fields)
    if ndim == 1:
        x = coords[names[0]]
        fig, axes = plt.subplots(1, n, figsize=(3.2 * n, 4.2), sharey=True)
        axes = np.atleast_1d(axes)
        steady, rate = {}, None
        if a.steady:
            with h5py.File(a.run, "r") as f:
                steady = dict(f["steady"].attrs) if "steady" in f else {}
                import re
                cfg = f["config"][()]
                cfg = cfg.decode() if isinstance(cfg, bytes) else str(cfg)
                m = re.search(r"^shear_rate = ([-+0-9.eE]+)", cfg, re.M)
                rate = float(m.group(1)) if m else None
        reference = {"volume_fraction": "phi", "mu": "mu", "inertial_number": "I", "p_star": "p_star",
                     "coordination": "C"}
        for axis, name in zip(axes, a.fields):
            v, e = pick(name)
            axis.plot(v, x, "-", color="C0", label="CG")
            if name == "velocity:x" and rate is not None:
                # Nodes at cell centres: L = x_0 + x_last. The packing may drift as a whole along x,
                # so the imposed gradient is drawn through the mean CG velocity.
                line = rate * (x - 0.5 * (x[0] + x[-1]))
                axis.plot(line + np.mean(v) - np.mean(line), x, "--", color="k", lw=1,
                          label=f"imposed rate {rate:.3g}")
            elif name in reference and reference[name] in steady:
                axis.axvline(steady[reference[name]], ls="--", color="k", lw=1, label="whole box")
            if e is not None and np.all(np.isfinite(e)):
                axis.fill_betweenx(x, v - 2 * e, v + 2 * e, color="C0", alpha=0.3, lw=0, label="±2 s.e.")
                axis.legend(fontsize=7, loc="best")
            axis.set_xlabel(name)
            axis.grid(alpha=0.3)
        axes[0].set_ylabel(names[0])
    else:
        fig, axes = plt.subplots(1, n, figsize=(4.2 * n, 3.8))
        axes = np.atleast_1d(axes)
        for axis, name in zip(axes, a.fields):
            v, _ = pick(name)
            mesh = axis.pcolormesh(coords[order[1]], coords[order[0]], v, shading="nearest")
            fig.colorbar(mesh, ax=axis)
            axis.set_xlabel(order[1])
            axis.set_ylabel(order[0])
            axis.set_title(name, fontsize=9)
            axis.set_aspect("equal")
    fig.suptitle((a.title + "\n" if a.title else "") + f"{a.cg} ({attrs.get('coordinates', '')}): {label}", fontsize=9)
    fig.tight_layout()
    fig.savefig(a.output, dpi=120)
    print(f"wrote {a.output}")


if __name__ == "__main__":
    main()
