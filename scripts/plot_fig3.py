#!/usr/bin/python3
"""Fig. 3 of Dury & Ristow (1999) from a segwave results database: the time evolution of the
segregation along the drum axis for one density ratio, as a heat map (time across, axial
position up, colour: q_excess(t, z), the segregation above the measured noise floor; --quantity
q for the raw parameter as the paper drew it, or c_large, mixing_index, q_floor), with the
segregation wave of each run drawn over it: its leading edges z_front(t) in the small half and
z_front_high(t) in the large half (white), and its peak (white dots).

A heat map rather than the paper's 3-D surface: a surface hides whatever lies behind a ridge,
while the map shows every (t, z) cell at once; the segregation wave of region B is a slanted band
whose slope is the front speed, and the front and the initial interface (z = 0) can be drawn on it.

With several replicas of the ratio the map is their mean (over the samples they share);
--replica picks one. A database of schema 1 has only q (and schema 1's front).

With several --ratio, one panel per ratio, one above the other (e.g. c_large(t, z) of every
ratio: the axial migration itself).

usage: plot_fig3.py RESULTS.sqlite --ratio R [--ratio R2 ...] [--quantity q_excess|q|c_large|mixing_index|q_floor]
                    [--replica N] [--out fig3.png]
"""
import argparse

from segwave_results import fail, has_column, open_results, ratios_with_samples, runs_at

QUANTITIES = ("q_excess", "q", "c_large", "mixing_index", "q_floor")
LABELS = {"q_excess": r"$q_{excess}(t, z)$ (above the noise floor)", "q": "q(t, z)",
          "c_large": r"large volume share $c_{large}(t, z)$", "mixing_index": "contact mixing index M(t, z)",
          "q_floor": r"noise floor $q_{floor}(t, z)$"}


def available(db):
    ratios = ratios_with_samples(db)
    return ", ".join(f"{r:g}" for r in ratios) or "none"


def load_map(db, database, ratio, quantity, replica):
    """The map of one ratio: {times, z, q (mean over the runs' shared samples), fronts, maps}."""
    import numpy as np
    new_fronts = has_column(db, "samples", "front_high")
    runs = runs_at(db, ratio)
    if replica is not None:
        runs = [r for r in runs if r[1] == replica]
    maps, fronts, times, z = [], [], None, None
    for key, rep in runs:
        extra = ", s.front_high, s.front_peak_z" if new_fronts else ", NULL, NULL"
        rows = db.execute(f"SELECT s.idx, s.time, s.front{extra} FROM samples s WHERE s.run_key = ? ORDER BY s.idx",
                          (key,)).fetchall()
        prof = db.execute(f"SELECT sample_idx, slice_idx, z, {quantity} FROM profile WHERE run_key = ? "
                          "ORDER BY sample_idx, slice_idx", (key,)).fetchall()
        if not rows or not prof:
            continue
        n_slices = max(p[1] for p in prof) + 1
        q = np.full((len(rows), n_slices), np.nan)
        for i, k, _, v in prof:
            q[i, k] = np.nan if v is None else v
        run_z = np.array([p[2] for p in prof[:n_slices]])
        t = np.array([r[1] for r in rows])
        if z is not None and (len(run_z) != len(z) or not np.allclose(run_z, z)):
            continue  # another slicing: not averaged with the first run
        z = run_z
        times = t if times is None or len(t) < len(times) else times
        maps.append(q)
        column = lambda j: np.array([np.nan if r[j] is None else r[j] for r in rows])  # noqa: E731
        fronts.append((rep, t, column(2), column(3), column(4)))
    if not maps:
        what = f"replica {replica} of " if replica is not None else ""
        fail(f"no samples for {what}density ratio {ratio:g} in {database} "
             f"(ratios with samples: {available(db)})")
    n = len(times)
    q = np.nanmean(np.stack([m[:n] for m in maps]), axis=0) if len(maps) > 1 else maps[0][:n]
    return {"ratio": ratio, "times": times, "z": z, "q": q, "fronts": fronts, "runs": len(maps),
            "new_fronts": new_fronts}


def draw_map(fig, ax, m, quantity, replica, vmax=None, compact=False):
    """One heat map with the fronts of its runs (compact: no peaks, short labels); returns the mesh."""
    import numpy as np
    times, z, q = m["times"], m["z"], m["q"]
    zmm = z * 1e3
    if quantity in ("c_large", "mixing_index"):
        vmin, top = (0.0, 1.0) if quantity == "c_large" else (-0.2, 1.0)
    else:
        vmin, top = 0.0, max(0.1, float(np.nanmax(q))) if np.isfinite(q).any() else 1.0
    mesh = ax.pcolormesh(times, zmm, q.T, shading="nearest", cmap="viridis", vmin=vmin, vmax=top if vmax is None else vmax)
    for k, (rep, t, front, front_high, peak) in enumerate(m["fronts"]):
        ax.plot(t, front * 1e3, color="white", lw=1.0, alpha=0.9, label="wave fronts" if k == 0 else None)
        ax.plot(t, front_high * 1e3, color="white", lw=1.0, alpha=0.9)
        if not compact:
            ax.plot(t, peak * 1e3, ".", color="white", ms=2.5, alpha=0.8,
                    label="wave peak" if k == 0 and m["new_fronts"] else None)
    ax.axhline(0.0, color="white", ls=":", lw=0.8)
    half = 0.5 * (zmm[1] - zmm[0]) if len(zmm) > 1 else 1.0
    ax.set_ylim(zmm[0] - half, zmm[-1] + half)
    ax.set_xlim(times[0], times[-1])
    ax.set_ylabel("z [mm]" if compact else "z [mm]  (small particles start at z < 0)")
    which = f"replica {replica}" if replica is not None else (f"mean of {m['runs']} runs" if m["runs"] > 1 else "1 run")
    ax.set_title(rf"{quantity}(t, z) at $\rho_s / \rho_l$ = {m['ratio']:g} ({which})", fontsize=9)
    if not compact and any(np.isfinite(f[2]).any() or np.isfinite(f[3]).any() for f in m["fronts"]):
        ax.legend(loc="upper right", fontsize=7, facecolor="0.3", labelcolor="white", framealpha=0.6)
    return mesh


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("database", help="results.sqlite of a study")
    ap.add_argument("--ratio", type=float, action="append", required=True,
                    help="density ratio rho_small / rho_large (repeatable: one panel per ratio, one colour scale)")
    ap.add_argument("--quantity", default="q_excess", choices=QUANTITIES, help="what the colour shows (default q_excess)")
    ap.add_argument("--replica", type=int, help="one replica instead of the mean over all")
    ap.add_argument("--out", help="PNG to write (default fig3_<ratio>.png)")
    args = ap.parse_args(argv)
    out = args.out or f"fig3_{'_'.join(f'{r:g}' for r in args.ratio)}.png"

    db = open_results(args.database)
    quantity = args.quantity
    if not has_column(db, "profile", quantity):
        if args.quantity != "q_excess":
            fail(f"{args.database} has no {quantity} (a database of schema 1): use --quantity q")
        quantity = "q"  # schema 1: the raw q is all there is
    maps = [load_map(db, args.database, r, quantity, args.replica) for r in args.ratio]

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    n = len(maps)
    if n == 1:
        fig, ax = plt.subplots(figsize=(7.0, 4.2), dpi=150)
        fig.colorbar(draw_map(fig, ax, maps[0], quantity, args.replica), ax=ax, label=LABELS[quantity])
        ax.set_xlabel("t [s]")
        fig.tight_layout()
    else:  # one colour scale, panels in two columns from four ratios on, the fronts as lines only
        cols = 2 if n >= 4 else 1
        rows = -(-n // cols)
        fig, axes = plt.subplots(rows, cols, figsize=(5.2 * cols + 1.2, 0.8 + 2.2 * rows), dpi=150, squeeze=False,
                                 sharex=True, sharey=True)
        vmax = None
        if quantity not in ("c_large", "mixing_index"):
            vmax = max([0.1] + [float(np.nanmax(m["q"])) for m in maps if np.isfinite(m["q"]).any()])
        for k, m in enumerate(maps):
            mesh = draw_map(fig, axes[k // cols][k % cols], m, quantity, args.replica, vmax, compact=True)
        for k in range(n, rows * cols):
            axes[k // cols][k % cols].set_visible(False)
        for c in range(cols):
            axes[rows - 1][c].set_xlabel("t [s]")
        fig.tight_layout(rect=(0, 0, 0.9, 1))
        fig.colorbar(mesh, ax=axes.ravel().tolist(), label=LABELS[quantity], fraction=0.03, pad=0.02)
    fig.savefig(out)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
