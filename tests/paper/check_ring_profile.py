#!/usr/bin/python3
"""Test of scripts/ring_profile.py (CTest): a file of spheres placed by hand, whose rings' counts
and large-volume shares are known exactly; the slab limits; the drum radius from the file's
parameters, from --params and from --radius; the refusals (exit 2, the file named).

usage: check_ring_profile.py SOURCE_DIR WORK_DIR
Exit 77 (skipped) when /usr/bin/python3 lacks numpy or h5py (scripts/setup installs them).
"""
import csv
import io
import pathlib
import shutil
import subprocess
import sys

try:
    import h5py
    import numpy as np
except ImportError as e:
    print(f"skipped: {e} (Debian: python3-numpy python3-h5py)")
    sys.exit(77)

source, work = pathlib.Path(sys.argv[1]), pathlib.Path(sys.argv[2])
script = source / "scripts" / "ring_profile.py"
failures = []


def check(cond, what):
    print(("ok: " if cond else "FAIL: ") + what)
    if not cond:
        failures.append(what)


def write(path, spheres, params=None):
    """spheres: (x, y, z, radius, species) rows; params: the checkpoint's segwave/params text."""
    a = np.array(spheres, float)
    with h5py.File(path, "w") as f:
        f["particles/all/position/value"] = a[:, :3]
        f["particles/all/radius/value"] = a[:, 3]
        f["particles/all/species/value"] = a[:, 4].astype(np.uint8)
        if params is not None:
            f["segwave/params"] = np.bytes_(params)


def run(args):
    res = subprocess.run([sys.executable, str(script)] + [str(a) for a in args], capture_output=True, text=True)
    return res.returncode, res.stdout, res.stderr


def table(out):
    return {r["ring"]: r for r in csv.DictReader(io.StringIO(out))}


shutil.rmtree(work, ignore_errors=True)
work.mkdir(parents=True)
s, l = 0.001, 0.0015  # small and large radii [m]
# R = 35 mm, 2 rings of 17.5 mm. Ring 0: 2 large and 1 small at r = 5 mm (one at z = 0.033, beyond
# the end slices); ring 1: 3 small at r = 20 mm and one small at r = 35.2 mm (pressed into the
# mantle: the outer ring), 1 large at exactly r = 17.5 mm (a boundary: the outer ring).
spheres = [(0.005, 0, 0, l, 1), (0, 0.005, 0.01, l, 1), (-0.005, 0, 0.033, s, 0),
           (0.02, 0, -0.01, s, 0), (0, -0.02, 0, s, 0), (-0.02, 0, 0.02, s, 0), (0.0352, 0, 0, s, 0),
           (0.0175, 0, 0, l, 1)]
ckpt = work / "checkpoint.h5"
write(ckpt, spheres, "drum.length = 0.07\ndrum.radius = 0.035\n")
rc, out, err = run([ckpt, "--rings", "2", "--format", "csv"])
t = table(out)
vs, vl = s ** 3, l ** 3
check(rc == 0 and [t["0"]["n_small"], t["0"]["n_large"], t["1"]["n_small"], t["1"]["n_large"]] == ["1", "2", "4", "1"],
      "whole drum: ring 0 holds 1 small and 2 large, ring 1 4 small (one pressed into the mantle) and the large on the boundary")
check(abs(float(t["0"]["large_volume_share"]) - 2 * vl / (2 * vl + vs)) < 1e-5 and
      abs(float(t["1"]["large_volume_share"]) - vl / (vl + 4 * vs)) < 1e-5 and
      abs(float(t["all"]["large_volume_share"]) - 3 * vl / (3 * vl + 5 * vs)) < 1e-5,
      "the large-volume shares by radius^3 (2 vl / (2 vl + vs), vl / (vl + 4 vs), the slab's)")
rc, out, err = run([ckpt, "--rings", "2", "--format", "csv", "--without-end-slices", "0.005"])
t = table(out)
check(rc == 0 and t["0"]["n_small"] == "0" and t["all"]["n_small"] == "4",
      "--without-end-slices 0.005: the sphere at z = 33 mm (the end slice) is left out")
rc, out, err = run([ckpt, "--rings", "2", "--format", "csv", "--z-from", "-0.02", "--z-to", "0.005"])
t = table(out)
check(rc == 0 and t["all"]["n_small"] == "3" and t["all"]["n_large"] == "2",
      "--z-from -0.02 --z-to 0.005: z = 10 and 20 mm and 33 mm out; the slab is [z0, z1)")
check(run([ckpt, "--rings", "2"])[1].count("\n") == 5, "the table: a heading, a header, 2 rings and the slab")
snap = work / "snapshot.h5"
write(snap, spheres)  # no parameters: a snapshot
rc, out, err = run([snap, "--rings", "2"])
check(rc == 2 and str(snap) in err and "--radius" in err, f"a snapshot without --radius or --params is refused ({err.strip()})")
(work / "params.txt").write_text("drum.radius = 0.070\ndrum.length = 0.07\n")
rc, out, err = run([snap, "--rings", "2", "--format", "csv", "--params", work / "params.txt"])
check(rc == 0 and table(out)["0"]["n_small"] == "4", "--params: R = 70 mm from params.txt, so ring 0 reaches 35 mm")
rc, out, err = run([snap, "--rings", "2", "--format", "csv", "--radius", "0.035"])
check(rc == 0 and table(out)["1"]["n_small"] == "4", "--radius 0.035: as the checkpoint's own")
for args, want in (([ckpt, "--rings", "0"], "--rings 0: out of range"),
                   ([ckpt, "--radius", "-1"], "--radius -1.0"),
                   ([ckpt, "--z-from", "0.01"], "come together"),
                   ([ckpt, "--z-from", "0.01", "--z-to", "0.0"], "z-from < z-to"),
                   ([ckpt, "--without-end-slices", "0.05"], "[0, L/2 = 0.035)"),
                   ([work / "missing.h5"], "missing.h5: not a readable HDF5 file")):
    rc, out, err = run(args)
    check(rc == 2 and want in err and not out, f"refused: {err.strip()}")
empty = work / "other.h5"
with h5py.File(empty, "w") as f:
    f["x"] = 1
rc, out, err = run([empty])
check(rc == 2 and "not a segwave checkpoint or snapshot" in err, f"an HDF5 file of something else: {err.strip()}")
print(f"{len(failures)} failures")
sys.exit(1 if failures else 0)
