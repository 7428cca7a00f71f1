#!/usr/bin/python3
"""Cut a small packing for the LAMMPS differential test out of assets/bench/dense_10000.txt.

Keeps the spheres lying wholly inside a cube of edge `edge` centred in the source cube, shifts them so
that the cube is [0, edge]^3, and optionally removes a deterministic fraction of them (a loose,
strongly unbalanced sample: the remaining pre-stressed contacts of the dense packing push the grains
apart, so many contacts slide and roll). Output: the box job's text format, '# N L' then 'x y z r' (m).

Standard library only (Debian's /usr/bin/python3 without numpy).
"""
import argparse
import sys


def read_packing(path):
    with open(path) as f:
        head = f.readline().split()
        if len(head) < 3 or head[0] != "#":
            raise SystemExit(f"{path}: first line must be '# N L'")
        n, edge = int(head[1]), float(head[2])
        spheres = [tuple(float(v) for v in line.split()) for line in f if line.strip() and not line.startswith("#")]
    if len(spheres) != n:
        raise SystemExit(f"{path}: header says {n} spheres, file has {len(spheres)}")
    return edge, spheres


def keep_fraction(index, fraction):
    """Deterministic pseudo-random choice (a 32-bit integer hash of the index): True keeps the sphere."""
    h = (index * 2654435761 + 12345) & 0xFFFFFFFF
    h ^= h >> 16
    h = (h * 2246822519) & 0xFFFFFFFF
    h ^= h >> 13
    return (h / 4294967296.0) >= fraction


def cut(spheres, source_edge, edge, remove_fraction, trim=0.0):
    """Spheres of the centred sub-cube of edge `edge`, shifted to [0, edge]^3.

    trim = 0: the spheres lying wholly inside. trim > 0: every sphere whose centre lies at least `trim`
    (m) inside every face, its radius cut to its distance from the nearest face where it crossed one, so
    the cut spheres touch the new walls and the packing stays jammed (no explosive release of the dense
    packing's stored overlaps)."""
    lo = 0.5 * (source_edge - edge)
    hi = lo + edge
    out = []
    for i, (x, y, z, r) in enumerate(spheres):
        if not keep_fraction(i, remove_fraction):
            continue
        if trim > 0.0:
            d = min(min(c - lo, hi - c) for c in (x, y, z))
            if d >= trim:
                out.append((x - lo, y - lo, z - lo, min(r, d)))
        elif all(lo <= c - r and c + r <= hi for c in (x, y, z)):
            out.append((x - lo, y - lo, z - lo, r))
    return out


def edge_for_count(spheres, source_edge, count, remove_fraction, trim):
    """Smallest centred sub-cube edge that holds at least `count` whole spheres (bisection)."""
    a, b = 0.0, source_edge
    for _ in range(60):
        m = 0.5 * (a + b)
        if len(cut(spheres, source_edge, m, remove_fraction, trim)) >= count:
            b = m
        else:
            a = m
    return b


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--source", required=True, help="source packing ('# N L' then 'x y z r')")
    ap.add_argument("--out", required=True, help="output packing file")
    g = ap.add_mutually_exclusive_group(required=True)
    g.add_argument("--edge", type=float, help="sub-cube edge, m")
    g.add_argument("--count", type=int, help="choose the edge so that about this many spheres remain")
    ap.add_argument("--trim", type=float, default=0.0,
                    help="keep spheres whose centre is at least this far (m) inside the sub-cube and cut their "
                         "radii to the faces (0: keep only the spheres wholly inside)")
    ap.add_argument("--radius-factor", type=float, default=1.0,
                    help="multiply every kept radius by this (< 1 removes the dense packing's stored overlaps)")
    ap.add_argument("--remove-fraction", type=float, default=0.0, help="fraction of spheres removed (0: none)")
    args = ap.parse_args()
    source_edge, spheres = read_packing(args.source)
    edge = args.edge if args.edge else edge_for_count(spheres, source_edge, args.count, args.remove_fraction, args.trim)
    if not 0.0 < edge <= source_edge:
        raise SystemExit(f"edge {edge} m outside (0, {source_edge}]")
    kept = cut(spheres, source_edge, edge, args.remove_fraction, args.trim)
    kept = [(x, y, z, r * args.radius_factor) for (x, y, z, r) in kept]
    if len(kept) < 10:
        raise SystemExit(f"only {len(kept)} spheres in the sub-cube")
    with open(args.out, "w") as f:
        f.write(f"# {len(kept)} {edge:.12e}\n")
        for s in kept:
            f.write(" ".join(f"{v:.12e}" for v in s) + "\n")
    print(f"make_packing: {len(kept)} spheres, edge {edge:.6e} m -> {args.out}", file=sys.stderr)


if __name__ == "__main__":
    main()
