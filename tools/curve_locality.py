#!/usr/bin/python3
"""How far apart in memory neighbouring cells end up when the cells of a cubic grid are put in
the order of a space-filling curve (the particles' order, NeighborList::spatial_order: Morton).

For each pair of neighbouring cells (the 13 directions of a half shell, no periodic wrap) it
takes the difference of their positions along the curve, and prints the fraction of pairs
farther apart than D cells, for the Morton (Z-order) curve and, for comparison, the Hilbert
curve. With ~4 particles per cell (SS4096's density, cells of 2 r_max + skin), a partner more
than ~1000 cells back in memory is ~4000 particles back: out of the core's L2 cache by the time
the pair loop reaches it (docs/performance.md, "Cost against system size").

usage: tools/curve_locality.py [CELLS_PER_SIDE]   (default 40: the 262144-particle bench_scaling box)
"""
import argparse

import numpy as np


def spread(c):
    c = np.asarray(c, dtype=np.uint64) & np.uint64(0x1FFFFF)
    for shift, mask in ((32, 0x1F00000000FFFF), (16, 0x1F0000FF0000FF), (8, 0x100F00F00F00F00F),
                        (4, 0x10C30C30C30C30C3), (2, 0x1249249249249249)):
        c = (c | (c << np.uint64(shift))) & np.uint64(mask)
    return c


def morton(x, y, z, bits):
    return (spread(x) | (spread(y) << np.uint64(1)) | (spread(z) << np.uint64(2))).astype(np.int64)


def hilbert(x, y, z, bits):
    """Skilling's transform (AIP Conf. Proc. 707, 381 (2004)) of the axes, then the bits interleaved."""
    X = [x.copy(), y.copy(), z.copy()]
    q = 1 << (bits - 1)
    while q > 1:
        p = q - 1
        for i in range(3):
            hit = (X[i] & q) != 0
            X[0] = np.where(hit, X[0] ^ p, X[0])
            t = np.where(hit, 0, (X[0] ^ X[i]) & p)
            X[0] ^= t
            X[i] ^= t
        q >>= 1
    for i in range(1, 3):
        X[i] ^= X[i - 1]
    t = np.zeros_like(x)
    q = 1 << (bits - 1)
    while q > 1:
        t = np.where((X[2] & q) != 0, t ^ (q - 1), t)
        q >>= 1
    for i in range(3):
        X[i] ^= t
    key = np.zeros_like(x)
    for b in range(bits - 1, -1, -1):
        for i in range(3):
            key = (key << 1) | ((X[i] >> b) & 1)
    return key


def neighbour_distances(rank, n):
    out = []
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            for dz in (-1, 0, 1):
                if (dx, dy, dz) <= (0, 0, 0):
                    continue
                def part(d, sign):
                    lo = max(0, sign * d)
                    return slice(lo, n - max(0, -sign * d))
                a = rank[part(dx, -1), part(dy, -1), part(dz, -1)]
                b = rank[part(dx, 1), part(dy, 1), part(dz, 1)]
                out.append(np.abs(a - b).ravel())
    return np.concatenate(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("cells_per_side", nargs="?", type=int, default=40,
                    help="cells along each side of the cubic grid (default 40: the 262144-particle box)")
    n = ap.parse_args().cells_per_side
    if n < 2:
        ap.error(f"cells_per_side = {n}: must be at least 2")
    bits = max(1, int(np.ceil(np.log2(n))))
    g = np.arange(n, dtype=np.int64)
    X, Y, Z = (a.ravel() for a in np.meshgrid(g, g, g, indexing="ij"))
    limits = (100, 300, 1000, 3000, 10000, 30000)
    print(f"{n}^3 cells; fraction of neighbouring cell pairs more than D cells apart along the curve")
    print("curve    " + " ".join(f"D={d:>6}" for d in limits))
    for name, curve in (("morton", morton), ("hilbert", hilbert)):
        key = curve(X, Y, Z, bits)
        rank = np.empty(n ** 3, dtype=np.int64)
        rank[np.argsort(key, kind="stable")] = np.arange(n ** 3)
        d = neighbour_distances(rank.reshape(n, n, n), n)
        print(f"{name:8s} " + " ".join(f"{(d > lim).mean():8.3f}" for lim in limits))


if __name__ == "__main__":
    main()
