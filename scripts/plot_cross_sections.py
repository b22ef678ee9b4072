#!/usr/bin/python3
"""Axial cross-sections of the drum from a run's snapshots: the paper's Fig. 4.

A grid of panels, one row per time and one column per axial position z. Each panel shows the
particles whose centres lie within a slab of +-(one large diameter) around z, as circles of their
true size in the x-y plane, seen from +z (the drum turns counter-clockwise), small particles
white, large ones gray, with the drum's circle. Within a panel the particles nearest the plane
are drawn on top.

Defaults, as in the paper: the snapshots nearest t = 1.3, 10.3 and 30.5 s (for a run too short
for those, three snapshots spread over the run, or all if there are at most three), and three
positions in the half the small particles filled at t = 0: z = -3/4, -1/2 and -1/4 of L/2, far
from the initial interface to near it, like Fig. 4 (a), (b), (c).

    scripts/plot_cross_sections.py runs/<key> [--times 1.3 10.3 30.5] [--z -0.026 -0.0175 -0.00875]
                                   [--slab 0.003] [--out fig4.png]

RUN_DIR is a run directory (its snapshots/ is used) or a snapshot directory itself; snapshots are
written by `study worker RUN_DIR --snapshot-interval SECONDS`. Times in s, lengths in m.
Needs python3-h5py, python3-numpy and python3-matplotlib (Debian).
"""
import argparse
import os
import re
import sys

PAPER_TIMES = (1.3, 10.3, 30.5)  # s, the rows of Fig. 4
SMALL_COLOUR, LARGE_COLOUR = "#ffffff", "#8a8a8a"
EDGE_COLOUR = "#303030"
GUIDE_COLOUR = "#1f5fbf"
SNAPSHOT_NAME = re.compile(r"^snapshot-(\d+)\.h5$")


def fail(message):
    print(f"plot_cross_sections.py: error: {message}", file=sys.stderr)
    sys.exit(2)


def import_modules():
    """h5py, numpy and matplotlib, imported once the arguments are checked (they take a while)."""
    global h5py, np, plt, EllipseCollection, Circle
    try:
        import h5py
        import numpy as np
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        from matplotlib.collections import EllipseCollection
        from matplotlib.patches import Circle
    except ImportError as e:
        fail(f"{e}; install the Debian packages python3-h5py python3-numpy python3-matplotlib")


def snapshot_files(path):
    """(directory, [(step, file)] in step order) of RUN_DIR/snapshots or of the directory itself."""
    if not os.path.isdir(path):
        fail(f"no such directory: {path}")
    for d in (os.path.join(path, "snapshots"), path):
        if not os.path.isdir(d):
            continue
        found = [(int(m.group(1)), os.path.join(d, n)) for n in os.listdir(d) if (m := SNAPSHOT_NAME.match(n))]
        if found:
            return d, sorted(found)
    fail(f"no snapshot-*.h5 in {path} or {os.path.join(path, 'snapshots')} "
         "(write them with `study worker RUN_DIR --snapshot-interval SECONDS`)")


def snapshot_time(file):
    try:
        with h5py.File(file, "r") as f:
            return float(f["segwave"].attrs["time"])
    except (OSError, KeyError) as e:
        fail(f"{file}: not a readable segwave snapshot ({e})")


def load(file):
    with h5py.File(file, "r") as f:
        a = f["segwave"].attrs
        return {
            "time": float(a["time"]),
            "step": int(a["step"]),
            "drum_radius": float(a["drum_radius"]),
            "drum_length": float(a["drum_length"]),
            "diameter": np.asarray(a["species_diameter"], dtype=float),
            "density": np.asarray(a["species_density"], dtype=float),
            "position": f["particles/all/position/value"][...],
            "radius": f["particles/all/radius/value"][...],
            "species": f["particles/all/species/value"][...],
        }


def nearest(times, t):
    return int(np.argmin(np.abs(times - t)))


def choose_rows(times, requested):
    """Indices of the snapshots to show, and a note for the user."""
    if requested:
        rows = [nearest(times, t) for t in requested]
        return rows, ", ".join(f"t = {t:g} s -> snapshot at {times[i]:.4g} s" for t, i in zip(requested, rows))
    if len(times) <= 3:
        return list(range(len(times))), "all snapshots (at most three)"
    rows = []
    for t in PAPER_TIMES:
        i = nearest(times, t)
        if i not in rows:
            rows.append(i)
    if len(rows) == 3:
        return rows, "the snapshots nearest the paper's t = 1.3, 10.3, 30.5 s"
    rows = [int(round(x)) for x in np.linspace(0, len(times) - 1, 4)[1:]]
    return rows, f"the run ends at t = {times[-1]:.4g} s, before the paper's times: three snapshots spread over it"


def draw_panel(ax, snap, z0, slab, letter, guide=None, note=None):
    x, y, z = snap["position"].T
    inside = np.flatnonzero(np.abs(z - z0) <= slab)
    inside = inside[np.argsort(-np.abs(z[inside] - z0), kind="stable")]  # nearest the plane on top
    large = snap["species"][inside] == 1
    colours = np.where(large, LARGE_COLOUR, SMALL_COLOUR)
    diameters = 2.0 * snap["radius"][inside]
    R = snap["drum_radius"]
    ax.add_collection(EllipseCollection(diameters, diameters, np.zeros(len(inside)), units="xy",
                                        offsets=np.column_stack([x[inside], y[inside]]), offset_transform=ax.transData,
                                        facecolors=colours, edgecolors=EDGE_COLOUR, linewidths=0.35))
    ax.add_patch(Circle((0.0, 0.0), R, fill=False, edgecolor="black", linewidth=1.2))
    if guide:  # the fitted free surface, the top layer below it and the core region r < R/2
        a, b, depth = guide["slope"], guide["intercept"], guide["top_depth"]
        xs = np.linspace(-R, R, 200)
        shift = depth * np.sqrt(1.0 + a * a)
        for offset, style in ((0.0, "-"), (shift, "--")):
            ys = b + a * xs - offset
            ok = xs ** 2 + ys ** 2 <= R * R
            ax.plot(xs[ok], ys[ok], style, color=GUIDE_COLOUR, lw=0.9)
        theta = np.linspace(0.0, 2.0 * np.pi, 300)
        cx, cy = 0.5 * R * np.cos(theta), 0.5 * R * np.sin(theta)
        below = b + a * cx - cy >= shift
        ax.plot(np.where(below, cx, np.nan), np.where(below, cy, np.nan), ":", color=GUIDE_COLOUR, lw=1.0)
    ax.set_xlim(-1.04 * R, 1.04 * R)
    ax.set_ylim(-1.04 * R, 1.04 * R)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    for side in ax.spines.values():
        side.set_visible(False)
    ax.text(0.02, 0.98, f"({letter})", transform=ax.transAxes, ha="left", va="top", fontsize=11)
    n_large = int(np.count_nonzero(large))
    ax.text(0.995, 0.005, f"{len(inside)} ({n_large} large)", transform=ax.transAxes, ha="right", va="bottom",
            fontsize=7, color="#555555")
    if note:
        ax.text(0.995, 0.995, note, transform=ax.transAxes, ha="right", va="top", fontsize=7, color="#333333")


def draw_figure(snaps, zs, slab, out, dpi=150, guides=None, notes=None, columns=None):
    """The grid: one row per snapshot, one column per z. guides[r]: the surface of row r (see
    draw_panel); notes[r][c]: the text under panel (r, c); columns[c]: the column's title."""
    first = snaps[0]
    L = first["drum_length"]
    panel, header = 3.0, 1.0  # inches: one panel, the three title lines above the grid
    height = panel * len(snaps) + header + 0.3
    fig, axes = plt.subplots(len(snaps), len(zs), figsize=(panel * len(zs) + 0.6, height), squeeze=False,
                             gridspec_kw={"wspace": 0.04, "hspace": 0.10})
    fig.subplots_adjust(top=1.0 - header / height)
    letters = "abcdefghijklmnopqrstuvwxyz"
    for r, snap in enumerate(snaps):
        for c, z0 in enumerate(zs):
            k = r * len(zs) + c
            draw_panel(axes[r][c], snap, z0, slab, letters[k] if k < len(letters) else str(k + 1),
                       guides[r] if guides else None, notes[r][c] if notes else None)
            if r == 0:
                axes[r][c].set_title(columns[c] if columns else f"z = {1000 * z0:.1f} mm", fontsize=11)
        axes[r][0].set_ylabel(f"t = {snap['time']:.3g} s", fontsize=11)
    ratio = first["density"][0] / first["density"][1]
    extra = "\nlines: fitted free surface, top layer (dashed), core r < R/2 (dotted)" if guides else ""
    fig.suptitle(f"Axial cross-sections: particles within ±{1000 * slab:.1f} mm of z, small white, large gray\n"
                 f"drum R = {1000 * first['drum_radius']:.1f} mm, L = {1000 * L:.1f} mm, "
                 f"ρ_small/ρ_large = {ratio:.3g}, initial interface at z = 0\n"
                 f"seen from +z, the drum turning counter-clockwise{extra}", fontsize=10)
    fig.savefig(out, dpi=dpi, bbox_inches="tight")
    plt.close(fig)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("run_dir", metavar="RUN_DIR_OR_SNAPSHOT_DIR")
    parser.add_argument("--times", type=float, nargs="+", metavar="T",
                        help="rows: the snapshots nearest these times [s] (default: 1.3 10.3 30.5)")
    parser.add_argument("--z", type=float, nargs="+", metavar="Z",
                        help="columns: axial positions [m] (default: -3/4, -1/2, -1/4 of L/2)")
    parser.add_argument("--slab", type=float, metavar="H",
                        help="half-width of the slab around each z [m] (default: one large diameter)")
    parser.add_argument("--out", default="fig4.png", help="output image (default: fig4.png)")
    parser.add_argument("--dpi", type=int, default=150)
    args = parser.parse_args(argv)

    directory, files = snapshot_files(args.run_dir)
    import_modules()
    times = np.array([snapshot_time(f) for _, f in files])
    rows, note = choose_rows(times, args.times)
    snaps = [load(files[i][1]) for i in rows]
    first = snaps[0]
    L = first["drum_length"]
    zs = args.z if args.z else [-0.75 * L / 2, -0.5 * L / 2, -0.25 * L / 2]
    slab = args.slab if args.slab is not None else float(first["diameter"][1])
    if not slab > 0:
        fail(f"--slab = {slab:g}: must be > 0 [m]")
    for z0 in zs:
        if abs(z0) > L / 2:
            fail(f"--z {z0:g} lies outside the drum (|z| <= L/2 = {L / 2:g} m)")
    draw_figure(snaps, zs, slab, args.out, args.dpi)
    print(f"{args.out}: rows {note}; snapshots from {directory}")


if __name__ == "__main__":
    main()
