#!/usr/bin/python3
"""Band table of finished split-bottom runs: per run and height the band centre R_c(z) and width
W(z) (erf fit of omega/Omega, with the fit's errors), the band-centre I, p*, phi, mu, C, and the
shear strain the band centre accumulated in the averaging window.

    tools/split_bottom_bands_table.py RUN.h5 [RUN.h5 ...] -o docs/results/split_bottom_bands.csv

Columns: omega_rev_s, gravity, z_mm, H_mm, Rc_mm, Rc_err, W_mm, W_err, I, p_star, phi, phi_err,
mu, mu_err, C, C_err, strain_in_window (lengths in mm, errors in the unit of their column).

- Band-centre nodes: the rule of the run itself (cases/split_bottom/split_bottom_output.cpp):
  at each height, the (r, z) nodes with particles whose CG strain rate exceeds
  measure.band_rate_fraction of the largest at that height, with positive pressure.
- I, p*, phi, mu, C: means over those nodes (the run's own /split_bottom/band_centre values);
  phi_err, mu_err, C_err: standard deviation over the nodes / sqrt(nodes), the spread across the
  band centre (the nodes are correlated over the kernel width, so read it as a lower bound; the
  second seed gives the run-to-run scatter).
- strain_in_window: mean band-centre CG strain rate x (run.time - measure.start_time), the
  strain accumulated while the fields were averaged. Rows below --min-strain (3) are reported
  on stderr.
- H_mm: the settled height 2<z> of the run.
- Heights whose coarse-graining cell (z +- half the row spacing) touches the floor or reaches
  past the free surface H are left out (their volume fraction counts the rough floor or the air
  above the pile: 0.09-0.53 at the top row of the Table-1 runs); --keep-boundary-rows keeps them.
"""
import argparse
import csv
import sys
import tomllib

import h5py
import numpy as np

COLUMNS = ["omega_rev_s", "gravity", "z_mm", "H_mm", "Rc_mm", "Rc_err", "W_mm", "W_err", "I", "p_star", "phi",
           "phi_err", "mu", "mu_err", "C", "C_err", "strain_in_window"]


def config_of(f):
    text = f["config"][()]
    return tomllib.loads(text.decode() if isinstance(text, bytes) else str(text))


def band_centre_nodes(fields, nr, k, fraction):
    """Indices (row k) of the band-centre nodes, as the run selects them."""
    row = slice(k * nr, (k + 1) * nr)
    count, rate, p = fields["count"][row], fields["strain_rate"][row], fields["pressure"][row]
    finite = np.isfinite(fields["inertial_number"][row] + fields["mu"][row] + fields["volume_fraction"][row]
                         + fields["coordination"][row])
    filled = (count >= 0.5) & np.isfinite(rate)
    if not filled.any() or rate[filled].max() <= 0:
        return np.array([], dtype=int)
    sel = filled & (rate > fraction * rate[filled].max()) & (p > 0) & finite
    return np.nonzero(sel)[0] + k * nr


def mean_err(values):
    n = len(values)
    return float(np.mean(values)), float(np.std(values, ddof=1) / np.sqrt(n)) if n > 1 else float("nan")


def inside_material(z, dz, height):
    """Is the coarse-graining cell [z - dz/2, z + dz/2] above the floor (z = 0) and below the surface?"""
    return z - dz / 2 > 1e-3 * dz and z + dz / 2 <= height


def rows_of(path, keep_boundary_rows=False):
    with h5py.File(path, "r") as f:
        cfg = config_of(f)
        sb = f["split_bottom"]
        a = dict(sb.attrs)
        nr = len(sb["grid/r"][:])
        fields = {k: sb["fields/" + k][:] for k in ("count", "strain_rate", "pressure", "inertial_number", "mu",
                                                    "volume_fraction", "coordination", "p_star")}
        band = {k: sb["band/" + k][:] for k in ("z", "centre", "centre_err", "width", "width_err", "fit_ok")}
    fraction = cfg.get("measure", {}).get("band_rate_fraction", 0.5)
    window = cfg["run"]["time"] - cfg["measure"]["start_time"]
    omega, gravity = cfg["drive"]["revolutions_per_second"], cfg["gravity"]["magnitude"]
    out = []
    dz = float(band["z"][1] - band["z"][0]) if len(band["z"]) > 1 else 0.0
    for k, z in enumerate(band["z"]):
        nodes = band_centre_nodes(fields, nr, k, fraction)
        if len(nodes) == 0 or not band["fit_ok"][k]:
            continue
        if not keep_boundary_rows and not inside_material(z, dz, a["settled_height"]):
            continue
        phi, phi_e = mean_err(fields["volume_fraction"][nodes])
        mu, mu_e = mean_err(fields["mu"][nodes])
        C, C_e = mean_err(fields["coordination"][nodes])
        out.append({"omega_rev_s": omega, "gravity": gravity, "z_mm": 1e3 * z, "H_mm": 1e3 * a["settled_height"],
                    "Rc_mm": 1e3 * band["centre"][k], "Rc_err": 1e3 * band["centre_err"][k],
                    "W_mm": 1e3 * band["width"][k], "W_err": 1e3 * band["width_err"][k],
                    "I": float(np.mean(fields["inertial_number"][nodes])), "p_star": float(np.mean(fields["p_star"][nodes])),
                    "phi": phi, "phi_err": phi_e, "mu": mu, "mu_err": mu_e, "C": C, "C_err": C_e,
                    "strain_in_window": float(np.mean(fields["strain_rate"][nodes])) * window})
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__.split("\n\n", 2)[2])
    ap.add_argument("runs", nargs="+", help="finished split-bottom run files (HDF5)")
    ap.add_argument("-o", "--output", default="docs/results/split_bottom_bands.csv", help="CSV to write")
    ap.add_argument("--min-strain", type=float, default=3.0, help="report rows whose window strain is below this")
    ap.add_argument("--keep-boundary-rows", action="store_true",
                    help="keep the heights whose cell touches the floor or reaches past the free surface")
    args = ap.parse_args()
    rows = []
    for path in args.runs:
        rows += rows_of(path, args.keep_boundary_rows)
    with open(args.output, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS, lineterminator="\n")
        w.writeheader()
        for r in rows:
            w.writerow({k: f"{v:.6g}" for k, v in r.items()})
    short = [r for r in rows if r["strain_in_window"] < args.min_strain]
    for r in short:
        print(f"warning: Omega {r['omega_rev_s']} rev/s, g {r['gravity']}, z {r['z_mm']:.1f} mm: strain in the window "
              f"{r['strain_in_window']:.2f} < {args.min_strain}", file=sys.stderr)
    print(f"{len(rows)} rows from {len(args.runs)} run(s) -> {args.output}")


if __name__ == "__main__":
    main()
