#!/usr/bin/python3
"""Error against cost (issue 11): one panel per metric, each setting of the studies a point at its
cost relative to the reference (x, logarithmic) and its difference from the reference in combined
standard errors of the replicas (y, |z| as its normal equivalent at the replicas' degrees of
freedom; one marker per density ratio), the Pareto front (the
least |z| at no more cost) drawn as a step line, the noise band |z| <= 2 shaded. The first panels:
the largest |z| of every setting over the headline metrics (with the family-wise 5 % bound of
the verdict), and the binary-collision restitution error.
The numbers are those of scripts/speed_accuracy.py.

usage: plot_speed_accuracy.py --reference REF.sqlite DB.sqlite [DB.sqlite ...] [--out chart.png]
                              [--metric NAME ...] [--all] [--exclude NAME ...] [--columns 4]
"""
import argparse
import math

from segwave_results import fail
from speed_accuracy import INSIDE_NOISE, analyse, parse_step_costs, short

MARKERS = "osD^v<>pP*X"


def pareto(points):
    """The running minimum of y over x ascending: [(x, y)] of the front."""
    front, best = [], math.inf
    for x, y in sorted(points):
        if y < best:
            best = y
            front.append((x, y))
    return front


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("databases", nargs="+", help="results.sqlite of the studies to chart")
    ap.add_argument("--reference", required=True, action="append",
                    help="results.sqlite whose one setting is the reference; repeat it for replicas split over studies")
    ap.add_argument("--out", default="speed_accuracy.png", help="PNG to write (default speed_accuracy.png)")
    ap.add_argument("--metric", action="append", default=[], help="only these metrics (repeatable); default all")
    ap.add_argument("--all", action="store_true", help="also the numerics' diagnostics (max_overlap, contacts)")
    ap.add_argument("--exclude", action="append", default=[], help="leave out this metric (or column); repeatable")
    ap.add_argument("--columns", type=int, default=4, help="panels per row (default 4)")
    ap.add_argument("--cost", default="steps", choices=["steps", "wall"],
                    help="cost from steps times --step-cost factors (default) or from recorded wall seconds")
    ap.add_argument("--step-cost", action="append", default=[], metavar="KEY=VALUE=FACTOR",
                    help="time per step of settings with KEY = VALUE relative to the default; repeatable")
    args = ap.parse_args()
    if args.columns < 1:
        fail(f"--columns = {args.columns}: must be >= 1")

    result = analyse(args.reference, args.databases, args.all, set(args.exclude), args.cost,
                     parse_step_costs(args.step_cost))
    settings = [s for s in result["settings"] if not s["reference"]]
    if not settings:
        fail("no setting besides the reference: nothing to chart (are the studies done? see `study status`)")
    metrics = sorted({r["metric"] for s in settings for r in s["metrics"]})
    if args.metric:
        unknown = [m for m in args.metric if m not in metrics]
        if unknown:
            fail(f"no metric {', '.join(unknown)} in these databases; there are: {', '.join(metrics)}")
        metrics = args.metric
    ratios = result["ratios"]

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = 2 + len(metrics)
    cols = min(args.columns, panels)
    rows = math.ceil(panels / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.3 * rows), dpi=110, squeeze=False)
    flat = [ax for row in axes for ax in row]
    for ax in flat[panels:]:
        ax.axis("off")
    colours = {s["label"]: plt.cm.tab20(i % 20) for i, s in enumerate(settings)}

    def panel(ax, title, points, ylabel, band=True):
        # points: [(label, cost, y, marker)]
        finite = [(c, y) for _, c, y, _ in points if c > 0 and not math.isnan(y) and not math.isinf(y)]
        for label, c, y, marker in points:
            if c > 0 and not math.isnan(y):
                ax.scatter([c], [min(y, 1e3)], marker=marker, color=colours[label], s=28, zorder=3)
        if finite:
            front = pareto(finite)
            xs = [p[0] for p in front]
            ys = [p[1] for p in front]
            ax.step(xs, ys, where="post", color="0.3", lw=1.0, zorder=2)
        if band:
            ax.axhspan(0, INSIDE_NOISE, color="0.9", zorder=0)
            ax.axhline(INSIDE_NOISE, color="0.5", lw=0.8, ls="--", zorder=1)
        ax.set_xscale("log")
        ax.set_title(title, fontsize=9)
        ax.set_xlabel(f"cost / reference ({settings[0]['cost_basis']})", fontsize=8)
        ax.set_ylabel(ylabel, fontsize=8)
        ax.tick_params(labelsize=7)

    worst = [(s["label"], s["cost"], s["headline_max_z_normal"], "o") for s in settings]
    panel(flat[0], "largest |z| of the headline metrics", worst, "|z| (normal equivalent)")
    bounds = [s["headline_bound"] for s in settings if not math.isnan(s["headline_bound"])]
    if bounds:
        flat[0].axhline(max(bounds), color="C3", lw=0.8, ls=":", zorder=1)
        flat[0].annotate("family-wise 5 %", (1, max(bounds)), xycoords=("axes fraction", "data"), ha="right",
                         va="bottom", fontsize=6, color="C3")
    for s in settings:
        if s["cost"] > 0 and not math.isnan(s["headline_max_z_normal"]):
            flat[0].annotate(short(s["label"]) + ("" if s["inside_noise"] else " (out)"),
                             (s["cost"], min(s["headline_max_z_normal"], 1e3)), fontsize=6,
                             xytext=(3, 2), textcoords="offset points")
    restitution = [(s["label"], s["cost"], 100 * s["restitution_error"], "o") for s in settings]
    panel(flat[1], "binary collision: restitution error, worst phase", restitution, "|e / e0 - 1| [%]", band=False)
    for k, m in enumerate(metrics, start=2):
        pts = []
        for s in settings:
            for r in s["metrics"]:
                if r["metric"] == m:
                    pts.append((s["label"], s["cost"], abs(r["z_normal"]), MARKERS[ratios.index(r["ratio"]) % len(MARKERS)]
                                if r["ratio"] in ratios else "x"))
        panel(flat[k], m, pts, "|z| (normal equivalent)")
    handles = [plt.Line2D([], [], marker=MARKERS[i % len(MARKERS)], ls="", color="0.3", label=f"ratio {r:g}")
               for i, r in enumerate(ratios)]
    handles += [plt.Line2D([], [], marker="s", ls="", color=colours[s["label"]], label=short(s["label"], 40))
                for s in settings]
    fig.legend(handles=handles, loc="lower center", ncol=min(6, len(handles)), fontsize=7, frameon=False)
    fig.suptitle("Speed against accuracy: each setting against the reference "
                 f"(shaded: inside noise, |z| <= {INSIDE_NOISE:g}; line: Pareto front)", fontsize=10)
    fig.tight_layout(rect=(0, 0.04 + 0.015 * math.ceil(len(handles) / 6), 1, 0.97))
    fig.savefig(args.out)
    print(f"wrote {args.out}: {len(settings)} settings, {len(metrics)} metrics, ratios "
          f"{', '.join(f'{r:g}' for r in ratios)}")


if __name__ == "__main__":
    main()
