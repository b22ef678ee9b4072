#!/usr/bin/python3
"""Which way a slab of the drum is segregated radially: the large-volume share of each ring around
the axis (the rings of q, docs/observables.md "Slices and rings": K rings of equal width R/K, a
particle in the ring of its centre, r >= R in the outer ring), from one checkpoint or snapshot.

q and q_excess say how far a slice is from a mixed state, not in which direction: a core of large
spheres (size segregation: ratio >= 1) and small spheres gathered at the mantle (light small
spheres pushed out by density, ratio 0.25) both read q > 0. This says which.

usage: scripts/ring_profile.py FILE [--rings 6] [--z-from Z0 --z-to Z1 | --without-end-slices W]
                               [--radius R] [--params params.txt] [--format table|csv]

FILE: a segwave checkpoint or snapshot (HDF5: particles/all/{position,radius,species}/value;
species 1 = large). The drum radius comes from --radius, else the checkpoint's own parameters,
else --params (a run directory's params.txt, for a snapshot). The slab: z in [Z0, Z1) [m], or the
whole drum without W at each cap (--without-end-slices 0.005: the paper study's end slices),
default the whole drum. Each row: ring k, its radii [mm], the small and large spheres whose
centres lie in it, and the large-volume share (volume by radius^3); the last row the slab's.
"""
import argparse
import math
import pathlib
import sys

from segwave_results import parse_params


def fail(message):
    print(f"ring_profile: error: {message}", file=sys.stderr)
    sys.exit(2)


def drum_params(f, args):
    """(radius, length or None) [m]: --radius, else the file's own parameters, else --params."""
    p = {}
    if "segwave/params" in f:
        raw = f["segwave/params"][()]
        p = parse_params(raw.decode() if isinstance(raw, bytes) else str(raw))
    elif args.params:
        try:
            p = parse_params(pathlib.Path(args.params).read_text())
        except OSError as e:
            fail(f"--params {args.params}: {e.strerror}")
    try:
        radius = args.radius if args.radius is not None else float(p["drum.radius"])
    except (KeyError, ValueError):
        fail(f"{args.file}: no drum.radius in the file (a snapshot): give --radius R or --params <run>/params.txt")
    length = float(p["drum.length"]) if "drum.length" in p else None
    return radius, length


def profile(x, y, z, radius_p, large, R, rings, z0, z1):
    """Rows (k, r_lo, r_hi, n_small, n_large, share) and the slab's total row."""
    import numpy as np
    inside = (z >= z0) & (z < z1)
    r = np.hypot(x, y)
    ring = np.minimum((r * rings / R).astype(int), rings - 1)
    vol = radius_p ** 3
    rows = []
    for k in range(rings):
        m = inside & (ring == k)
        v, vl = float(vol[m].sum()), float(vol[m & large].sum())
        rows.append((k, k * R / rings, (k + 1) * R / rings, int((m & ~large).sum()), int((m & large).sum()),
                     vl / v if v > 0 else math.nan))
    v, vl = float(vol[inside].sum()), float(vol[inside & large].sum())
    total = ("all", 0.0, R, int((inside & ~large).sum()), int((inside & large).sum()), vl / v if v > 0 else math.nan)
    return rows, total


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("file")
    ap.add_argument("--rings", type=int, default=6, help="rings of equal width (default 6, the study's)")
    ap.add_argument("--z-from", type=float, help="slab start z [m]")
    ap.add_argument("--z-to", type=float, help="slab end z [m]")
    ap.add_argument("--without-end-slices", type=float, metavar="W", help="leave out W [m] at each cap")
    ap.add_argument("--radius", type=float, help="drum radius [m] (else from the file or --params)")
    ap.add_argument("--params", help="a run's params.txt (for a snapshot, which has no parameters)")
    ap.add_argument("--format", choices=("table", "csv"), default="table")
    args = ap.parse_args(argv)
    if not 1 <= args.rings <= 10000:
        fail(f"--rings {args.rings}: out of range; allowed: an integer in [1, 10000]")
    if args.radius is not None and not args.radius > 0:
        fail(f"--radius {args.radius}: allowed: a radius > 0 [m]")
    if (args.z_from is None) != (args.z_to is None):
        fail("--z-from and --z-to come together")
    if args.without_end_slices is not None and args.z_from is not None:
        fail("--without-end-slices or --z-from/--z-to, not both")
    try:
        import h5py
        import numpy as np
    except ImportError as e:
        fail(f"{e} (Debian: python3-numpy python3-h5py)")
    try:
        f = h5py.File(args.file, "r")
    except OSError as e:
        fail(f"{args.file}: not a readable HDF5 file ({e})")
    with f:
        for name in ("position", "radius", "species"):
            if f"particles/all/{name}/value" not in f:
                fail(f"{args.file}: no particles/all/{name}/value: not a segwave checkpoint or snapshot")
        pos = np.asarray(f["particles/all/position/value"][:], float)
        rad = np.asarray(f["particles/all/radius/value"][:], float)
        species = np.asarray(f["particles/all/species/value"][:])
        R, L = drum_params(f, args)
    if pos.ndim != 2 or pos.shape[1] != 3 or len(rad) != len(pos) or len(species) != len(pos):
        fail(f"{args.file}: particles/all/position, radius and species do not match")
    z0, z1 = -math.inf, math.inf
    if args.z_from is not None:
        z0, z1 = args.z_from, args.z_to
        if not z0 < z1:
            fail(f"--z-from {z0} --z-to {z1}: allowed: z-from < z-to")
    elif args.without_end_slices is not None:
        if L is None:
            fail(f"{args.file}: no drum.length to take the end slices from: give --params or --z-from/--z-to")
        if not 0 <= args.without_end_slices < L / 2:
            fail(f"--without-end-slices {args.without_end_slices}: allowed: [0, L/2 = {L / 2:g}) m")
        z0, z1 = -L / 2 + args.without_end_slices, L / 2 - args.without_end_slices
    rows, total = profile(pos[:, 0], pos[:, 1], pos[:, 2], rad, species == 1, R, args.rings, z0, z1)
    if args.format == "csv":
        print("ring,r_lo_mm,r_hi_mm,n_small,n_large,large_volume_share")
        for k, lo, hi, ns, nl, share in rows + [total]:
            print(f"{k},{lo * 1e3:.6g},{hi * 1e3:.6g},{ns},{nl},{share:.6g}")
    else:
        print(f"{args.file}: z in [{z0:g}, {z1:g}) m, {args.rings} rings of {R / args.rings * 1e3:.4g} mm")
        print(f"{'ring':>5} {'r [mm]':>13} {'small':>7} {'large':>7} {'large share':>12}")
        for k, lo, hi, ns, nl, share in rows + [total]:
            print(f"{k!s:>5} {lo * 1e3:6.2f}-{hi * 1e3:6.2f} {ns:7d} {nl:7d} {share:12.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
