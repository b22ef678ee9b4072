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

usage: plot_fig2.py RESULTS.sqlite [--out fig2.png] [--logx] [--mixing]
"""
import argparse
import math

from segwave_results import fail, has_column, open_results

REGION_BOUNDARY = 0.8  # the paper's dotted line between regions B and A
# Plateau means of the summary table beside q_inf (db/analysis.h), drawn when present.
EXTRA = ("q_excess_inf", "q_floor_inf", "mixing_index_inf")


def mean_and_error(values, own_stderr):
    """Mean of the runs' values and its standard error as Database::query_fig2 computes them."""
    values = [v for v in values if v is not None]
    n = len(values)
    if n == 0:
        return float("nan"), float("nan")
    mean = sum(values) / n
    if n >= 2:
        return mean, math.sqrt(sum((v - mean) ** 2 for v in values) / (n - 1)) / math.sqrt(n)
    return mean, own_stderr if own_stderr is not None else float("nan")


def fig2_rows(db):
    """[{ratio, runs, q_inf: (mean, err), q_excess_inf: ..., ...}] over done runs with a q_inf."""
    names = ["q_inf"] + [n for n in EXTRA if has_column(db, "summary", n)]
    cols = ", ".join(f"s.{n}, s.{n}_stderr" for n in names)
    rows = db.execute(
        f"SELECT r.density_ratio, {cols} FROM runs r JOIN summary s ON s.run_key = r.key "
        "WHERE r.status = 'done' AND s.q_inf IS NOT NULL ORDER BY r.density_ratio, r.replica, r.key").fetchall()
    groups = []
    for row in rows:
        if not groups or groups[-1]["ratio"] != row[0]:
            groups.append({"ratio": row[0], "values": {n: [] for n in names},
                           "own": {n: row[2 + 2 * k] for k, n in enumerate(names)}})
        for k, n in enumerate(names):
            groups[-1]["values"][n].append(row[1 + 2 * k])
    out = []
    for g in groups:
        entry = {"ratio": g["ratio"], "runs": len(g["values"]["q_inf"])}
        for n in names:
            entry[n] = mean_and_error(g["values"][n], g["own"][n])
        out.append(entry)
    return out, names


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("database", help="results.sqlite of a study")
    ap.add_argument("--out", default="fig2.png", help="PNG to write (default fig2.png)")
    ap.add_argument("--logx", action="store_true", help="logarithmic density-ratio axis")
    ap.add_argument("--mixing", action="store_true", help="also the contact mixing index (mixing_index_inf)")
    args = ap.parse_args()

    db = open_results(args.database)
    rows, names = fig2_rows(db)
    if not rows:
        fail(f"no finished run with a q_inf in {args.database} (is the study done? see `study status`)")

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    def series(name):
        return [r[name][0] for r in rows], [0.0 if math.isnan(r[name][1]) else r[name][1] for r in rows]

    ratio = [r["ratio"] for r in rows]
    q, err = series("q_inf")
    fig, ax = plt.subplots(figsize=(6.0, 4.2), dpi=150)
    tops = [y + e for y, e in zip(q, err)]
    if "q_floor_inf" in names:
        floor, floor_err = series("q_floor_inf")
        ok = [(x, f, e) for x, f, e in zip(ratio, floor, floor_err) if not math.isnan(f)]
        if ok:
            xs, fs, es = zip(*ok)
            ax.fill_between(xs, 0.0, [f + e for f, e in zip(fs, es)], color="0.85", lw=0,
                            label=r"noise floor $q_{floor,\infty}$ (shuffled species)")
            ax.plot(xs, fs, color="0.6", lw=0.8)
    ax.errorbar(ratio, q, yerr=err, fmt="o-", color="black", ecolor="0.35", capsize=3, markersize=5, lw=1,
                label=r"$q_\infty$")
    if "q_excess_inf" in names:
        qe, qe_err = series("q_excess_inf")
        if any(not math.isnan(v) for v in qe):
            ax.errorbar(ratio, qe, yerr=qe_err, fmt="s--", color="tab:blue", ecolor="tab:blue", capsize=2,
                        markersize=4, lw=1, label=r"$q_{excess,\infty}$ (above the floor)")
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
    top = max(t for t in tops if not math.isnan(t))
    ax.set_ylim(0.0, max(0.1, 1.25 * top))
    ax.axvline(REGION_BOUNDARY, color="black", ls=":", lw=1.2)
    for label, dx, ha in (("B", -8, "right"), ("A", 8, "left")):
        ax.annotate(label, xy=(REGION_BOUNDARY, 1.0), xycoords=("data", "axes fraction"), xytext=(dx, -6),
                    textcoords="offset points", ha=ha, va="top", fontsize=12)
    ax.set_xlabel(r"density ratio $\rho_s / \rho_l$")
    ax.set_ylabel(r"$q_\infty$", fontsize=12)
    total = sum(r["runs"] for r in rows)
    ax.set_title(f"final amount of segregation ({total} runs; error bars: standard error)", fontsize=9)
    ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    fig.savefig(args.out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
