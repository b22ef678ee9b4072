#!/usr/bin/python3
"""Wave front z_f(t) and penetration depth of the large particles against time, from a segwave
results database, for one or more density ratios (default: every ratio with samples). Each run
is one line; the replicas of a ratio share its colour. Definitions in docs/observables.md.

usage: plot_front.py RESULTS.sqlite [--ratio R ...] [--out front.png]
"""
import argparse

from segwave_results import fail, open_results, ratio_colour, ratios_with_samples, runs_at


def series(db, ratio):
    """[(replica, key, t, z_front, penetration)] per run at this ratio (relative 1e-9, as `study query`)."""
    out = []
    runs = runs_at(db, ratio)
    nan = float("nan")
    for key, replica in runs:
        rows = db.execute("SELECT time, front, penetration FROM samples WHERE run_key = ? ORDER BY idx",
                          (key,)).fetchall()
        if rows:
            out.append((replica, key, [r[0] for r in rows], [nan if r[1] is None else r[1] * 1e3 for r in rows],
                        [nan if r[2] is None else r[2] * 1e3 for r in rows]))
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("database", help="results.sqlite of a study")
    ap.add_argument("--ratio", type=float, action="append", help="density ratio (repeatable; default: all)")
    ap.add_argument("--out", default="front.png", help="PNG to write (default front.png)")
    args = ap.parse_args(argv)

    db = open_results(args.database)
    have = ratios_with_samples(db)
    if not have:
        fail(f"no samples in {args.database} (has the study run?)")
    ratios = args.ratio or have
    data = []
    for r in ratios:
        s = series(db, r)
        if not s:
            fail(f"no samples for density ratio {r:g} in {args.database} "
                 f"(ratios with samples: {', '.join(f'{x:g}' for x in have)})")
        data.append((r, s))
    row = db.execute("SELECT min(z) FROM profile").fetchone()
    end_slice = None if row is None or row[0] is None else row[0] * 1e3

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_f, ax_p) = plt.subplots(2, 1, figsize=(6.5, 6.0), dpi=150, sharex=True)
    for j, (ratio, runs) in enumerate(data):
        c = ratio_colour(plt, j, len(data))
        label = rf"$\rho_s/\rho_l$ = {ratio:g}" + (f" ({len(runs)} runs)" if len(runs) > 1 else "")
        for k, (replica, key, t, front, pen) in enumerate(runs):
            ax_f.plot(t, front, color=c, lw=1.1, alpha=0.85, label=label if k == 0 else None)
            ax_p.plot(t, pen, color=c, lw=1.1, alpha=0.85, label=label if k == 0 else None)
    for ax in (ax_f, ax_p):
        ax.axhline(0.0, color="0.5", ls=":", lw=0.8)
        if end_slice is not None:
            ax.axhline(end_slice, color="0.3", ls="--", lw=0.8)
        ax.grid(alpha=0.25)
    if end_slice is not None:
        ax_f.annotate("end-cap slice", xy=(1.0, end_slice), xycoords=("axes fraction", "data"), xytext=(-4, 3),
                      textcoords="offset points", ha="right", va="bottom", fontsize=7, color="0.3")
    ax_f.set_ylabel(r"wave front $z_f$ [mm]")
    ax_p.set_ylabel("penetration of large particles [mm]")
    ax_p.set_xlabel("t [s]")
    ax_f.set_title("segregation wave front and penetration into the small-particle half", fontsize=9)
    ax_f.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    fig.savefig(args.out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
