#!/usr/bin/python3
"""Fig. 3 of Dury & Ristow (1999) from a segwave results database: the time evolution of the
segregation parameter q(t, z) along the drum axis for one density ratio, as a heat map (time
across, axial position up, q as colour), with the wave front z_f(t) of each run drawn over it.

A heat map rather than the paper's 3-D surface: a surface hides whatever lies behind a ridge,
while the map shows every (t, z) cell at once; the segregation wave of region B is a slanted band
whose slope is the front speed, and the front and the initial interface (z = 0) can be drawn on it.

With several replicas of the ratio the map is their mean (over the samples they share);
--replica picks one.

usage: plot_fig3.py RESULTS.sqlite --ratio R [--replica N] [--out fig3.png]
"""
import argparse

from segwave_results import fail, open_results


def runs_at(db, ratio):
    """[(key, replica)] of the runs at this ratio (to a relative 1e-9, as `study query`)."""
    return db.execute("SELECT key, replica FROM runs WHERE abs(density_ratio - ?1) <= 1e-9 * abs(?1) "
                      "ORDER BY replica, key", (ratio,)).fetchall()


def available(db):
    ratios = [r[0] for r in db.execute("SELECT DISTINCT r.density_ratio FROM runs r JOIN samples s ON "
                                       "s.run_key = r.key ORDER BY r.density_ratio")]
    return ", ".join(f"{r:g}" for r in ratios) or "none"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("database", help="results.sqlite of a study")
    ap.add_argument("--ratio", type=float, required=True, help="density ratio rho_small / rho_large")
    ap.add_argument("--replica", type=int, help="one replica instead of the mean over all")
    ap.add_argument("--out", help="PNG to write (default fig3_<ratio>.png)")
    args = ap.parse_args()
    out = args.out or f"fig3_{args.ratio:g}.png"

    db = open_results(args.database)
    runs = runs_at(db, args.ratio)
    if args.replica is not None:
        runs = [r for r in runs if r[1] == args.replica]
    import numpy as np
    maps, fronts, times, z = [], [], None, None
    for key, replica in runs:
        rows = db.execute("SELECT s.idx, s.time, s.front FROM samples s WHERE s.run_key = ? ORDER BY s.idx",
                          (key,)).fetchall()
        prof = db.execute("SELECT sample_idx, slice_idx, z, q FROM profile WHERE run_key = ? "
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
        fronts.append((replica, t, np.array([np.nan if r[2] is None else r[2] for r in rows])))
    if not maps:
        what = f"replica {args.replica} of " if args.replica is not None else ""
        fail(f"no samples for {what}density ratio {args.ratio:g} in {args.database} "
             f"(ratios with samples: {available(db)})")
    n = len(times)
    q = np.nanmean(np.stack([m[:n] for m in maps]), axis=0) if len(maps) > 1 else maps[0][:n]

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.0, 4.2), dpi=150)
    zmm = z * 1e3
    vmax = max(0.1, float(np.nanmax(q))) if np.isfinite(q).any() else 1.0
    mesh = ax.pcolormesh(times, zmm, q.T, shading="nearest", cmap="viridis", vmin=0.0, vmax=vmax)
    fig.colorbar(mesh, ax=ax, label="q(t, z)")
    for k, (replica, t, front) in enumerate(fronts):
        ax.plot(t, front * 1e3, color="white", lw=1.0, alpha=0.9, label="wave front $z_f$" if k == 0 else None)
    ax.axhline(0.0, color="white", ls=":", lw=0.8)
    half = 0.5 * (zmm[1] - zmm[0]) if len(zmm) > 1 else 1.0
    ax.set_ylim(zmm[0] - half, zmm[-1] + half)
    ax.set_xlim(times[0], times[-1])
    ax.set_xlabel("t [s]")
    ax.set_ylabel("z [mm]  (small particles start at z < 0)")
    which = f"replica {args.replica}" if args.replica is not None else (
        f"mean of {len(maps)} runs" if len(maps) > 1 else "1 run")
    ax.set_title(rf"segregation q(t, z) at $\rho_s / \rho_l$ = {args.ratio:g} ({which})", fontsize=9)
    if any(np.isfinite(f[2]).any() for f in fronts):
        ax.legend(loc="upper right", fontsize=7, facecolor="0.3", labelcolor="white", framealpha=0.6)
    fig.tight_layout()
    fig.savefig(out)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
