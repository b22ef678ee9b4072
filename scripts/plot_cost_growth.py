#!/usr/bin/python3
"""Cost growth chart (issue 11): particle-steps/s on one and two threads and resident bytes per
sphere against the number of spheres, from the JSON of `bench/cost-growth --json FILE`
(bench/README.md, "Cost growth"). Left: speed (logarithmic spheres; the one-thread speed is the
mean of one thread bound to each CPU); right: bytes per sphere and the two-thread speed-up.

usage: plot_cost_growth.py cost-growth.json [--out cost_growth.png] [--title TEXT]
"""
import argparse
import json
import math
import sys


def fail(msg):
    sys.stderr.write(f"plot_cost_growth.py: error: {msg}\n")
    sys.exit(1)


def load_rows(path):
    try:
        with open(path) as f:
            data = json.load(f)
    except OSError as e:
        fail(f"cannot read {path}: {e.strerror}")
    except json.JSONDecodeError as e:
        fail(f"{path}: not JSON ({e.msg} at line {e.lineno}); expected the file of bench/cost-growth --json")
    rows = data.get("rows") if isinstance(data, dict) else None
    if not isinstance(rows, list) or not rows:
        fail(f"{path}: no \"rows\"; expected the file of bench/cost-growth --json")
    need = ("particles", "pss_1", "pss_2", "bytes_per_particle")
    for i, r in enumerate(rows):
        for k in need:
            v = r.get(k) if isinstance(r, dict) else None
            if not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
                fail(f"{path}: rows[{i}].{k} = {v!r}: expected a number > 0")
    return sorted(rows, key=lambda r: r["particles"]), data


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("json", help="the file of bench/cost-growth --json")
    ap.add_argument("--out", default="cost_growth.png", help="PNG to write (default cost_growth.png)")
    ap.add_argument("--title", default="", help="a line under the title (e.g. the machine)")
    args = ap.parse_args(argv)
    rows, data = load_rows(args.json)

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = [r["particles"] for r in rows]
    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 4), dpi=110)
    left.plot(n, [r["pss_1"] / 1e6 for r in rows], "o-", label="1 thread")
    left.plot(n, [r["pss_2"] / 1e6 for r in rows], "s-", label="2 threads")
    left.set_xscale("log")
    left.set_xlabel("spheres")
    left.set_ylabel("million particle-steps / s")
    left.set_ylim(bottom=0)
    left.grid(alpha=0.3)
    left.legend(fontsize=8)
    left.set_title("speed", fontsize=10)
    right.plot(n, [r["bytes_per_particle"] for r in rows], "o-", color="C2", label="bytes / sphere (resident)")
    right.set_xscale("log")
    right.set_xlabel("spheres")
    right.set_ylabel("bytes per sphere", color="C2")
    right.set_ylim(bottom=0)
    right.grid(alpha=0.3)
    twin = right.twinx()
    twin.plot(n, [r["pss_2"] / r["pss_1"] for r in rows], "s--", color="C3", label="speed-up, 2 / 1 threads")
    twin.set_ylabel("speed-up 2 / 1 threads", color="C3")
    twin.set_ylim(0, 2.2)
    right.set_title("memory and speed-up", fontsize=10)
    for r in rows:
        left.annotate(f"{r.get('contacts_per_particle', float('nan')):.1f} c/s", (r["particles"], r["pss_1"] / 1e6),
                      fontsize=6, xytext=(3, -9), textcoords="offset points")
    sub = f"dt {data.get('dt', '?')} s; labels: contacts per sphere" + (f"; {args.title}" if args.title else "")
    fig.suptitle("segwave cost growth: the paper's bed repeated along the axis\n" + sub, fontsize=10)
    fig.tight_layout()
    fig.savefig(args.out)
    print(f"wrote {args.out}: {len(rows)} sizes, {n[0]} to {n[-1]} spheres")
    return 0


if __name__ == "__main__":
    sys.exit(main())
