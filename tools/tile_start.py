#!/usr/bin/python3
"""Tiles a Lees-Edwards start file (bench/data/ss4096_start.txt format) C x C x C times.

Every copy keeps the local flow of the original: positions shifted by whole box lengths, the x
velocity raised by gammadot * (y shift) so that it still includes the streaming profile of the
larger box, ids renumbered. Same density, contact network and shear rate at every size.
    usage: tools/tile_start.py START_FILE COPIES OUT_FILE
"""
import sys

if len(sys.argv) > 1 and sys.argv[1] in ("-h", "--help"):
    print(__doc__.strip())
    sys.exit(0)


def main():
    if len(sys.argv) != 4:
        sys.exit(__doc__)
    src, copies_text, out = sys.argv[1:4]
    if not copies_text.isdigit() or int(copies_text) < 1:
        sys.exit(f"tile_start.py: COPIES = {copies_text!r}: a whole number >= 1 is expected")
    copies = int(copies_text)
    try:
        with open(src) as f:
            header = f.readline()
            rows = [line.split() for line in f if line.strip() and not line.startswith('#')]
    except OSError as e:
        sys.exit(f"tile_start.py: cannot read START_FILE {src!r}: {e.strerror}")
    kv = dict(tok.split('=', 1) for tok in header.split() if '=' in tok)
    missing = [k for k in ('Lx', 'Ly', 'Lz') if k not in kv]
    if missing:
        sys.exit(f"tile_start.py: START_FILE {src!r}: the header line must give {', '.join(missing)}=<length>")
    L = [float(kv[k]) for k in ('Lx', 'Ly', 'Lz')]
    rate = float(kv.get('gammadot', 0))
    n = len(rows) * copies ** 3
    fields = header.split()
    for i, tok in enumerate(fields):
        key = tok.split('=', 1)[0]
        if key == 'N':
            fields[i] = f"N={n}"
        elif key in ('Lx', 'Ly', 'Lz'):
            fields[i] = f"{key}={copies * L['xyz'.index(key[1])]:.10f}"
        elif tok.startswith('SS'):
            fields[i] = f"SS{n}"
    with open(out, 'w') as f:
        f.write(' '.join(fields) + '\n')
        next_id = 1
        for c in range(copies):
            for b in range(copies):
                for a in range(copies):
                    sx, sy, sz = a * L[0], b * L[1], c * L[2]
                    for r in rows:
                        x, y, z, rad, vx, vy, vz = map(float, r[1:8])
                        f.write(f"{next_id} {x + sx:.12g} {y + sy:.12g} {z + sz:.12g} {rad:.12g} "
                                f"{vx + rate * sy:.12g} {vy:.12g} {vz:.12g}\n")
                        next_id += 1


if __name__ == '__main__':
    main()
