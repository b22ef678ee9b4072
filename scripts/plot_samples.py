#!/usr/bin/python3
"""Any per-sample observable of a segwave results database against time, for one or more
density ratios (default: every ratio with samples): one line per run, the replicas of a ratio in
its colour, the plateau window of the first run shaded. For example the dynamic angle of repose
(default), q_mean, q_excess_mean, mixing_index_drum, interface_width, flowing_layer_thickness.
The observables and their units: docs/observables.md (the registry table).

usage: plot_samples.py RESULTS.sqlite [--quantity angle_of_repose] [--ratio R ...] [--out samples.png]
"""
import argparse

from segwave_results import fail, has_column, open_results, ratio_colour, ratios_with_samples, runs_at, sample_arrays

UNITS = {"angle_of_repose": "degree", "front": "m", "penetration": "m", "bed_height": "m", "interface_width": "m",
         "flowing_layer_thickness": "m", "surface_speed": "m/s", "kinetic_energy": "J"}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("database", help="results.sqlite of a study")
    ap.add_argument("--quantity", default="angle_of_repose", help="a per-sample observable (default angle_of_repose)")
    ap.add_argument("--ratio", type=float, action="append", help="density ratio (repeatable; default: all)")
    ap.add_argument("--out", default="samples.png", help="PNG to write (default samples.png)")
    args = ap.parse_args(argv)

    db = open_results(args.database)
    if args.quantity in ("time", "idx", "step", "run_key") or not has_column(db, "samples", args.quantity):
        names = [r[1] for r in db.execute("PRAGMA table_info(samples)") if r[1] not in ("run_key", "idx", "step", "time")]
        fail(f"{args.database} has no per-sample observable {args.quantity!r} (it has: {', '.join(names)})")
    have = ratios_with_samples(db)
    if not have:
        fail(f"no samples in {args.database} (has the study run?)")
    for r in args.ratio or []:
        if not runs_at(db, r):
            fail(f"no samples for density ratio {r:g} in {args.database} (ratios with samples: "
                 f"{', '.join(f'{x:g}' for x in have)})")
    ratios = args.ratio or have

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 4.0), dpi=150)
    window = None
    for j, ratio in enumerate(ratios):
        c = ratio_colour(plt, j, len(ratios))
        runs = runs_at(db, ratio)
        for k, (key, replica) in enumerate(runs):
            t, v = sample_arrays(db, key, (args.quantity,))
            label = rf"$\rho_s/\rho_l$ = {ratio:g}" + (f" ({len(runs)} runs)" if len(runs) > 1 else "")
            ax.plot(t, v[args.quantity], color=c, lw=1.0, alpha=0.85, label=label if k == 0 else None)
            if window is None:
                row = db.execute("SELECT window_start, window_end, last_time FROM summary WHERE run_key = ?", (key,)).fetchone()
                if row and row[0] is not None:
                    window = (row[0], row[1] if row[1] is not None else row[2])
    if window and window[1] is not None:
        ax.axvspan(window[0], window[1], color="0.9", zorder=0, label="plateau window")
    ax.grid(alpha=0.25)
    ax.set_xlabel("t [s]")
    unit = UNITS.get(args.quantity)
    ax.set_ylabel(args.quantity.replace("_", " ") + (f" [{unit}]" if unit else ""))
    ax.set_title(f"{args.quantity} against time, every run", fontsize=9)
    ax.legend(fontsize=7, loc="best", ncol=2)
    fig.tight_layout()
    fig.savefig(args.out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
