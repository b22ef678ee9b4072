#!/usr/bin/python3
"""The noise floor of q against the number of particles per slice (docs/noise-floor.png): random,
well-mixed half-disc beds of the paper's spheres (2 mm and 3 mm at equal bed volumes, 77 % small
in number, each centre one own radius inside the mantle) in a 35 mm drum, written as LAMMPS dumps
and measured by `study observe` itself: the floor q_floor (mean over the shuffles) with its spread
q_floor_sd, and the raw q of the same beds, for 4, 6 and 8 rings. Prints the table of
docs/observables.md.

usage: plot_noise_floor.py STUDY_BINARY [--out docs/noise-floor.png] [--seeds 2]
"""
import argparse
import json
import math
import os
import subprocess
import tempfile

R, SLICE, SLICES = 0.035, 0.005, 14
COUNTS = (50, 100, 250, 500, 1000, 2000, 4000, 16000)
RINGS = (4, 6, 8)


def random_bed(rng, n_per_slice):
    """Rows (type, radius, x, y, z) of SLICES slices of n_per_slice particles each."""
    rows = []
    n_small = round(0.771 * n_per_slice)
    for k in range(SLICES):
        z_lo = -SLICES * SLICE / 2 + k * SLICE
        for i in range(n_per_slice):
            small = i < n_small
            r = 0.001 if small else 0.0015
            rr = (R - r) * math.sqrt(rng.random())
            phi = -math.pi * rng.random()
            rows.append((1 if small else 2, r, rr * math.cos(phi), rr * math.sin(phi), z_lo + SLICE * rng.random()))
    return rows


def observe(study, rows, rings, seed, tmp):
    path = os.path.join(tmp, "bed.dump")
    with open(path, "w") as f:
        f.write(f"ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n{len(rows)}\nITEM: BOX BOUNDS ff ff ff\n"
                f"{-R} {R}\n{-R} {R}\n{-0.035} {0.035}\nITEM: ATOMS id type radius x y z\n")
        for i, (t, r, x, y, z) in enumerate(rows):
            f.write(f"{i + 1} {t} {r!r} {x!r} {y!r} {z!r}\n")
    out = subprocess.run([study, "observe", path, "--drum-radius", str(R), "--drum-length", str(SLICES * SLICE),
                          "--rings", str(rings), "--seed", str(seed), "--format", "json"],
                         check=True, capture_output=True, text=True).stdout
    return json.loads(out)["slices"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("study", help="the study binary (build/study/study)")
    ap.add_argument("--out", default="docs/noise-floor.png")
    ap.add_argument("--seeds", type=int, default=2, help="beds per point (each gives 14 slices)")
    args = ap.parse_args()
    import random
    results = {}  # (rings, n) -> (mean floor, mean sd, mean q)
    with tempfile.TemporaryDirectory() as tmp:
        for n in COUNTS:
            for rings in RINGS:
                floors, sds, qs = [], [], []
                for seed in range(1, args.seeds + 1):
                    rows = random_bed(random.Random(1000 * n + seed), n)
                    for s in observe(args.study, rows, rings, seed, tmp):
                        floors.append(s["q_floor"])
                        sds.append(s["q_floor_sd"])
                        qs.append(s["q"])
                results[(rings, n)] = (sum(floors) / len(floors), sum(sds) / len(sds), sum(qs) / len(qs))
    print("| particles per slice | " + " | ".join(f"q_floor, {k} rings" for k in RINGS) + " | raw q, 6 rings |")
    print("|---:|" + "---:|" * (len(RINGS) + 1))
    for n in COUNTS:
        cells = [f"{results[(k, n)][0]:.3f} ± {results[(k, n)][1]:.3f}" for k in RINGS]
        print(f"| {n:,} | " + " | ".join(cells) + f" | {results[(6, n)][2]:.3f} |")

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6.0, 4.0), dpi=120)
    for k, colour in zip(RINGS, ("tab:blue", "tab:orange", "tab:green")):
        f = [results[(k, n)][0] for n in COUNTS]
        sd = [results[(k, n)][1] for n in COUNTS]
        ax.plot(COUNTS, f, "o-", color=colour, lw=1.2, ms=4, label=f"q_floor, {k} rings")
        ax.fill_between(COUNTS, [a - b for a, b in zip(f, sd)], [a + b for a, b in zip(f, sd)], color=colour,
                        alpha=0.15, lw=0)
    ax.plot(COUNTS, [results[(6, n)][2] for n in COUNTS], "k.--", lw=0.8, label="raw q of the same beds, 6 rings")
    for n, label in ((170, "quick drum"), (950, "paper drum")):
        ax.axvline(n, color="0.5", ls=":", lw=0.8)
        ax.annotate(label, (n, 0.98), xycoords=("data", "axes fraction"), rotation=90, va="top", ha="right",
                    fontsize=7, color="0.4")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("particles per slice")
    ax.set_ylabel("q of a well-mixed slice")
    ax.set_title("noise floor: mean and spread over 32 relabellings (random beds, 35 mm drum)", fontsize=8)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.25, which="both")
    fig.tight_layout()
    fig.savefig(args.out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
