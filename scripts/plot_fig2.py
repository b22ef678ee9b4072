#!/usr/bin/python3
"""Fig. 2 of Dury & Ristow (1999) from a segwave results database: the final amount of
segregation q_inf (mean over the replicas of each density ratio, with its standard error)
against the density ratio rho_small / rho_large, with the noise floor q_floor_inf as a grey band
(q of the same particles with shuffled species: what a well-mixed drum reads), q_excess_inf (the
segregation above that floor) and, with --mixing, the contact mixing index; the dotted line at
0.8 separates regions B (left, little radial segregation) and A (right, strong radial
segregation).

The numbers are those of `study query fig2` (done runs only; see docs/database.md). A database of
schema 1 has no floor: only q_inf is drawn.

With --mixing-panel the contact mixing indices go into a second panel (the paper's q fails once
the heavy core leaves the axis, ratio > 2; the mixing index does not care where the core sits).
Error bars: the standard error of `study query fig2`, or with --error u the uncertainty of
docs/results-method.md; --replicas shows each run's value.

usage: plot_fig2.py RESULTS.sqlite [--out fig2.png] [--logx] [--mixing] [--mixing-panel]
                    [--error stderr|u] [--replicas]
"""
import argparse
import math

from segwave_results import fail, open_results, plateau_table

REGION_BOUNDARY = 0.8  # the paper's dotted line between regions B and A
# Plateau means of the summary table beside q_inf (db/analysis.h), drawn when present.
EXTRA = ("q_excess_inf", "q_floor_inf", "mixing_index_inf", "mixing_index_drum_inf")


def fig2_rows(db):
    """[{ratio, runs, q_inf: {value, stderr, u, per_run, ...}, ...}] (segwave_results.plateau_table)."""
    rows = plateau_table(db, ("q_inf",) + EXTRA)
    names = ["q_inf"] + [n for n in EXTRA if rows and n in rows[0]]
    return rows, names


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("database", help="results.sqlite of a study")
    ap.add_argument("--out", default="fig2.png", help="PNG to write (default fig2.png)")
    ap.add_argument("--logx", action="store_true", help="logarithmic density-ratio axis")
    ap.add_argument("--mixing", action="store_true", help="also the contact mixing index (mixing_index_inf)")
    ap.add_argument("--mixing-panel", action="store_true",
                    help="the contact mixing indices (slices and drum) in a second panel below")
    ap.add_argument("--error", choices=("stderr", "u"), default="stderr",
                    help="error bars: stderr as `study query fig2` (default), or u: the larger of the block "
                         "standard error and the replica spread (docs/results-method.md)")
    ap.add_argument("--replicas", action="store_true", help="each run's value as a small open marker")
    args = ap.parse_args(argv)

    db = open_results(args.database)
    rows, names = fig2_rows(db)
    if not rows:
        fail(f"no finished run with a q_inf in {args.database} (is the study done? see `study status`)")

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    which = "u" if args.error == "u" else "stderr"

    def series(name):
        return ([r[name]["value"] for r in rows],
                [0.0 if math.isnan(r[name][which]) else r[name][which] for r in rows])

    ratio = [r["ratio"] for r in rows]
    panels = 2 if args.mixing_panel and "mixing_index_inf" in names else 1
    fig, axes = plt.subplots(panels, 1, figsize=(6.0, 4.2 if panels == 1 else 7.0), dpi=150, sharex=True, squeeze=False)
    ax = axes[0][0]

    def replicas(a, name, style):
        if not args.replicas:
            return
        for r in rows:
            if r["runs"] > 1:
                a.plot([r["ratio"]] * len(r[name]["per_run"]), r[name]["per_run"], style, mfc="none", ms=4, mew=0.7,
                       alpha=0.8)

    q, err = series("q_inf")
    tops = [y + e for y, e in zip(q, err)]
    if "q_floor_inf" in names:
        floor, floor_err = series("q_floor_inf")
        ok = [(x, f, e) for x, f, e in zip(ratio, floor, floor_err) if not math.isnan(f)]
        if ok:
            xs, fs, es = zip(*ok)
            if len(xs) == 1:  # one ratio (a study under way): a short band, visible as a band
                xs, fs, es = (xs[0] - 0.02, xs[0] + 0.02), fs * 2, es * 2
            ax.fill_between(xs, 0.0, [f + e for f, e in zip(fs, es)], color="0.85", lw=0,
                            label=r"noise floor $q_{floor,\infty}$ (shuffled species)")
            ax.plot(xs, fs, color="0.6", lw=0.8)
    ax.errorbar(ratio, q, yerr=err, fmt="o-", color="black", ecolor="0.35", capsize=3, markersize=5, lw=1,
                label=r"$q_\infty$")
    replicas(ax, "q_inf", "o")
    if "q_excess_inf" in names:
        qe, qe_err = series("q_excess_inf")
        if any(not math.isnan(v) for v in qe):
            ax.errorbar(ratio, qe, yerr=qe_err, fmt="s--", color="tab:blue", ecolor="tab:blue", capsize=2,
                        markersize=4, lw=1, label=r"$q_{excess,\infty}$ (above the floor)")
            replicas(ax, "q_excess_inf", "s")
            tops += [y + e for y, e in zip(qe, qe_err) if not math.isnan(y)]
    if args.mixing and "mixing_index_inf" in names:
        m, m_err = series("mixing_index_inf")
        if any(not math.isnan(v) for v in m):
            ax.errorbar(ratio, m, yerr=m_err, fmt="^:", color="tab:green", ecolor="tab:green", capsize=2,
                        markersize=4, lw=1, label="contact mixing index")
            tops += [y + e for y, e in zip(m, m_err) if not math.isnan(y)]
    for x, y, n in zip(ratio, q, (r["runs"] for r in rows)):
        if n > 1:
            ax.annotate(f"n={n}", (x, y), textcoords="offset points", xytext=(6, -12), fontsize=7, color="0.4")
    top = max(t for t in tops if not math.isnan(t))
    ax.set_ylim(0.0, max(0.1, 1.25 * top))
    ax.set_ylabel(r"$q_\infty$", fontsize=12)
    if panels == 2:
        mx = axes[1][0]
        for name, fmt, colour, label in (("mixing_index_inf", "^-", "tab:green", "slices (radial)"),
                                         ("mixing_index_drum_inf", "v--", "tab:purple", "whole drum (axial and radial)")):
            if name not in names:
                continue
            m, m_err = series(name)
            if any(not math.isnan(v) for v in m):
                mx.errorbar(ratio, m, yerr=m_err, fmt=fmt, color=colour, ecolor=colour, capsize=2, markersize=4, lw=1,
                            label=label)
                replicas(mx, name, fmt[0])
        mx.axhline(0.0, color="0.5", lw=0.8)
        mx.set_ylabel("contact mixing index M")
        mx.legend(fontsize=7, loc="best", title="does not depend on where the core sits", title_fontsize=7)
    bottom = axes[-1][0]
    if args.logx:
        bottom.set_xscale("log")
        bottom.xaxis.set_major_locator(matplotlib.ticker.LogLocator(subs=(1.0, 2.0, 3.0, 5.0)))
        bottom.xaxis.set_major_formatter(matplotlib.ticker.FormatStrFormatter("%g"))
        bottom.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    lo, hi = min(ratio), max(ratio)
    pad = (hi / lo) ** 0.08 if args.logx and lo > 0 else None
    if pad:
        bottom.set_xlim(min(lo, REGION_BOUNDARY) / pad, max(hi, REGION_BOUNDARY) * pad)
    else:
        span = max(hi, REGION_BOUNDARY) - min(lo, REGION_BOUNDARY)
        bottom.set_xlim(min(lo, REGION_BOUNDARY) - 0.06 * span, max(hi, REGION_BOUNDARY) + 0.06 * span)
    for a in (x[0] for x in axes):
        a.axvline(REGION_BOUNDARY, color="black", ls=":", lw=1.2)
    for label, dx, ha in (("B", -8, "right"), ("A", 8, "left")):
        ax.annotate(label, xy=(REGION_BOUNDARY, 1.0), xycoords=("data", "axes fraction"), xytext=(dx, -6),
                    textcoords="offset points", ha=ha, va="top", fontsize=12)
    bottom.set_xlabel(r"density ratio $\rho_s / \rho_l$")
    total = sum(r["runs"] for r in rows)
    bars = ("standard error" if which == "stderr" else
            "u = max(block standard error, replica spread)") + ("; open markers: replicas" if args.replicas else "")
    ax.set_title(f"final amount of segregation ({total} run{'' if total == 1 else 's'})\nerror bars: {bars}", fontsize=8)
    ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    fig.savefig(args.out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
