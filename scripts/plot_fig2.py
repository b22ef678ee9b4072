#!/usr/bin/python3
"""Fig. 2 of Dury & Ristow (1999) from a segwave results database: the final amount of
segregation q_inf (mean over the replicas of each density ratio, with its standard error)
against the density ratio rho_small / rho_large, the dotted line at 0.8 separating regions
B (left, little radial segregation) and A (right, strong radial segregation).

The numbers are those of `study query fig2` (done runs only; see docs/database.md).

usage: plot_fig2.py RESULTS.sqlite [--out fig2.png] [--logx]
"""
import argparse
import math

from segwave_results import fail, open_results

REGION_BOUNDARY = 0.8  # the paper's dotted line between regions B and A


def fig2_rows(db):
    """[(ratio, q_inf, stderr, runs)] as Database::query_fig2 computes them."""
    rows = db.execute(
        "SELECT r.density_ratio, s.q_inf, s.q_inf_stderr FROM runs r JOIN summary s ON s.run_key = r.key "
        "WHERE r.status = 'done' AND s.q_inf IS NOT NULL ORDER BY r.density_ratio, r.replica, r.key").fetchall()
    groups = []
    for ratio, q, own_stderr in rows:
        if not groups or groups[-1][0] != ratio:
            groups.append([ratio, [], own_stderr])
        groups[-1][1].append(q)
    out = []
    for ratio, qs, own_stderr in groups:
        n = len(qs)
        mean = sum(qs) / n
        if n >= 2:
            stderr = math.sqrt(sum((q - mean) ** 2 for q in qs) / (n - 1)) / math.sqrt(n)
        else:
            stderr = own_stderr if own_stderr is not None else float("nan")
        out.append((ratio, mean, stderr, n))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("database", help="results.sqlite of a study")
    ap.add_argument("--out", default="fig2.png", help="PNG to write (default fig2.png)")
    ap.add_argument("--logx", action="store_true", help="logarithmic density-ratio axis")
    args = ap.parse_args()

    db = open_results(args.database)
    rows = fig2_rows(db)
    if not rows:
        fail(f"no finished run with a q_inf in {args.database} (is the study done? see `study status`)")

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ratio = [r[0] for r in rows]
    q = [r[1] for r in rows]
    err = [0.0 if math.isnan(r[2]) else r[2] for r in rows]
    fig, ax = plt.subplots(figsize=(6.0, 4.2), dpi=150)
    ax.errorbar(ratio, q, yerr=err, fmt="o-", color="black", ecolor="0.35", capsize=3, markersize=5, lw=1)
    for x, y, n in zip(ratio, q, (r[3] for r in rows)):
        if n > 1:
            ax.annotate(f"n={n}", (x, y), textcoords="offset points", xytext=(6, -12), fontsize=7, color="0.4")
    if args.logx:
        ax.set_xscale("log")
        ax.xaxis.set_major_locator(matplotlib.ticker.LogLocator(subs=(1.0, 2.0, 3.0, 5.0)))
        ax.xaxis.set_major_formatter(matplotlib.ticker.FormatStrFormatter("%g"))
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    lo, hi = min(ratio), max(ratio)
    pad = (hi / lo) ** 0.08 if args.logx and lo > 0 else None
    if pad:
        ax.set_xlim(min(lo, REGION_BOUNDARY) / pad, max(hi, REGION_BOUNDARY) * pad)
    else:
        span = max(hi, REGION_BOUNDARY) - min(lo, REGION_BOUNDARY)
        ax.set_xlim(min(lo, REGION_BOUNDARY) - 0.06 * span, max(hi, REGION_BOUNDARY) + 0.06 * span)
    top = max(y + e for y, e in zip(q, err))
    ax.set_ylim(0.0, max(0.1, 1.2 * top))
    ax.axvline(REGION_BOUNDARY, color="black", ls=":", lw=1.2)
    for label, dx, ha in (("B", -8, "right"), ("A", 8, "left")):
        ax.annotate(label, xy=(REGION_BOUNDARY, 1.0), xycoords=("data", "axes fraction"), xytext=(dx, -6),
                    textcoords="offset points", ha=ha, va="top", fontsize=12)
    ax.set_xlabel(r"density ratio $\rho_s / \rho_l$")
    ax.set_ylabel(r"$q_\infty$", fontsize=12)
    total = sum(r[3] for r in rows)
    ax.set_title(f"final amount of segregation ({total} runs; error bars: standard error)", fontsize=9)
    fig.tight_layout()
    fig.savefig(args.out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
