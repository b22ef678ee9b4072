#!/usr/bin/python3
"""Test of scripts/paper_results (CTest): the whole pipeline on the synthetic paper study of
segwave_synthetic_db --paper, every output file checked (PNG header and decode, CSV columns and
rows), every comparison number checked against what the synthetic study was built to contain
(its truth.json), regeneration from the output directory byte for byte, and its refusals; with
--tiny, the pipeline on a real tiny study given by its sweep file (runs no longer in the sweep are
left out).

usage: check_paper_results.py SYNTHETIC_DB_TOOL STUDY_BINARY SOURCE_DIR WORK_DIR [--tiny]
Exit 77 (skipped) when /usr/bin/python3 lacks numpy, matplotlib or h5py (scripts/setup installs them).
"""
import csv
import hashlib
import json
import math
import os
import pathlib
import shutil
import subprocess
import sys

try:
    import h5py  # noqa: F401
    import matplotlib
    import numpy  # noqa: F401
except ImportError as e:
    print(f"skipped: {e} (Debian: python3-numpy python3-matplotlib python3-h5py)")
    sys.exit(77)
matplotlib.use("Agg")
import matplotlib.image  # noqa: E402

tool, study_bin, source, work = sys.argv[1:5]
tiny = "--tiny" in sys.argv[5:]
source = pathlib.Path(source)
pipeline = source / "scripts" / "paper_results"
work = pathlib.Path(work)
failures = []


def check(cond, what):
    print(("ok: " if cond else "FAIL: ") + what)
    if not cond:
        failures.append(what)
    return cond


def run(args, want_ok=True):
    res = subprocess.run([sys.executable, str(pipeline)] + [str(a) for a in args] + ["--study", study_bin],
                         capture_output=True, text=True)
    if want_ok and res.returncode != 0:
        print(res.stdout, res.stderr)
        sys.exit(f"FAIL: paper_results {' '.join(map(str, args))} exited {res.returncode}")
    return res


def near(a, b, tol):
    return a is not None and b is not None and abs(a - b) <= tol


def rows(path):
    with open(path, newline="") as f:
        return list(csv.reader(f))


def digest(directory):
    """sha256 of every file; not SQLite's -wal and -shm, which any reader of a WAL database makes."""
    return {str(p.relative_to(directory)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(directory.rglob("*")) if p.is_file() and not p.name.endswith(("-wal", "-shm"))}


def check_outputs(out, ratios, runs_per_ratio, samples, slices, figures):
    manifest = json.loads((out / "manifest.json").read_text())
    names = [f["name"] for f in manifest["files"]]
    check(all((out / n).is_file() and (out / n).stat().st_size > 0 for n in names), "every file of the manifest exists")
    listed = {str(p.relative_to(out)) for p in out.rglob("*") if p.is_file()} - {"manifest.json"}
    check(listed == set(names), f"the directory holds exactly the manifest's files ({len(names)})")
    for png in figures:
        path = out / png
        ok = path.is_file() and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        if ok:
            img = matplotlib.image.imread(path)
            ok = img.shape[0] > 300 and img.shape[1] > 300
        check(ok, f"{png} is a PNG that decodes")
    fig2 = rows(out / "fig2.csv")
    check(fig2[0][:4] == ["density_ratio", "q_inf", "q_inf_stderr", "runs"] and "q_excess_inf" in fig2[0],
          "fig2.csv has the columns of study query fig2")
    check([float(r[0]) for r in fig2[1:]] == ratios, f"fig2.csv has one row per ratio {ratios}")
    check(rows(out / "runs.csv")[0][:4] == ["key", "density_ratio", "replica", "status"]
          and len(rows(out / "runs.csv")) == 1 + sum(runs_per_ratio), "runs.csv lists every run")
    for r, n in zip(ratios, runs_per_ratio):
        tag = f"{r:g}"
        front, prof, samp = (rows(out / f"{w}_ratio{tag}.csv") for w in ("front", "profile", "samples"))
        check(front[0][:5] == ["t", "z_front", "penetration", "replica", "run_key"] and len(front) == 1 + n * samples,
              f"front_ratio{tag}.csv: columns and {n} x {samples} rows")
        check(prof[0][:5] == ["t", "z", "q", "replica", "run_key"] and "q_excess" in prof[0] and "c_large" in prof[0]
              and len(prof) == 1 + n * samples * slices, f"profile_ratio{tag}.csv: columns and rows")
        check(samp[0][:2] == ["t", "kinetic_energy"] and "angle_of_repose" in samp[0] and len(samp) == 1 + n * samples,
              f"samples_ratio{tag}.csv: columns and rows")
    again = subprocess.run([study_bin, "query", "fig2", str(out), "--format", "csv"], capture_output=True, text=True)
    check(again.returncode == 0 and again.stdout == (out / "fig2.csv").read_text(),
          "the copied results.sqlite answers study query fig2 as fig2.csv says")
    table = rows(out / "comparison.csv")
    check(table[0][:6] == ["id", "value", "uncertainty", "unit", "paper_value", "verdict"], "comparison.csv columns")
    return json.loads((out / "comparison.json").read_text())


def wave_gaps(study, runs, dt):
    """The wave's track (docs/results-method.md, "The wave"): on a copy of the synthetic study,
    replica 0's wave is silenced in the small half for longer than the track's gap halfway to its
    arrival (it ends there: no arrival, even though its end slice is reached later), replica 1's for
    one sample only (a missed sample: it arrives as before)."""
    import sqlite3
    sys.path.insert(0, str(source / "scripts"))
    import paper_compare
    gapped = work / "gapped"
    shutil.copytree(study, gapped)
    db = sqlite3.connect(gapped / "results.sqlite")
    keys = {rep: key for key, rep in db.execute("SELECT key, replica FROM runs WHERE abs(density_ratio - 0.5) < 1e-9")}
    times = {}
    for rep, key in keys.items():
        times[rep] = [t for (t,) in db.execute("SELECT time FROM samples WHERE run_key = ? ORDER BY idx", (key,))]

    def silence(rep, lo, hi):
        idx = [i for i, t in enumerate(times[rep]) if lo < t <= hi]
        db.executemany("UPDATE profile SET q = q_floor, q_excess = 0 WHERE run_key = ? AND sample_idx = ? AND z < 0",
                       [(keys[rep], i) for i in idx])
        return idx

    s0, s1 = runs[0], runs[1]
    cut = (s0["start_time"] + s0["arrival_time"]) / 2
    long_gap = silence(0, cut, cut + paper_compare.WAVE_GAP + dt)  # 3 samples: 1.5 s between two with a wave
    one = silence(1, (s1["start_time"] + s1["arrival_time"]) / 2, (s1["start_time"] + s1["arrival_time"]) / 2 + dt)
    db.commit()
    db.close()
    check(len(long_gap) == 3 and len(one) == 1, "silenced: 3 samples of replica 0, 1 of replica 1")
    out = work / "gapped-paper"
    run([gapped, "--out", out, "--no-figures"])
    doc = json.loads((out / "comparison.json").read_text())
    items = {i["id"]: i for i in doc["items"]}
    w = {r["replica"]: r["small"] for r in doc["tables"]["wave"]["runs"]}
    last_before = max(t for t in times[0] if t <= cut)
    check(w[0]["arrival_time"] is None and near(w[0]["track_end_time"], last_before, 1e-12)
          and near(w[0]["end_slice_wave"], s0["arrival_time"], 1e-12),
          f"replica 0: its track ends at {w[0]['track_end_time']} s (silenced after {last_before} s) and no arrival, "
          f"though a wave includes the end slice at {w[0]['end_slice_wave']} s")
    check(w[0]["reach"] > s0["reach"], f"replica 0: it got to {w[0]['reach']} m, short of the cap ({s0['reach']} m unsilenced)")
    check(near(w[1]["arrival_time"], s1["arrival_time"], 1e-12), "replica 1: one missed sample, the same arrival")
    a = items["wave.arrival"]
    check(a["verdict"] == "differs" and near(a["value"], s1["arrival_time"], 1e-12) and a["per_run"][0] is None,
          "wave.arrival: differs (one run's wave ends before the cap), the value from the run that arrives")
    check(items["wave.reach"]["verdict"] == "reported" and near(items["wave.reach"]["paper_value"], -0.035, 1e-12),
          f"wave.reach: reported, against the cap at {items['wave.reach']['paper_value']} m (the synthetic drum: L = 70 mm)")


def synthetic():
    study = work / "study"
    subprocess.run([tool, "--paper", str(study)], check=True)
    truth = json.loads((study / "truth.json").read_text())
    out = work / "paper"
    before = digest(study)
    # The angle's reference: a side-by-side summary (scripts/angle_side_by_side's summary.json).
    angle = work / "angle.json"
    angle.write_text(json.dumps({"from_s": 0.5, "to_s": 2.0, "every_s": 0.25,
                                 "segwave": {"frames": 7, "mean_deg": 30.0, "sd_deg": 0.5, "se_deg": 0.2},
                                 "lammps": {"frames": 7, "mean_deg": 29.5, "sd_deg": 0.5, "se_deg": 0.2}}))
    run([study, "--out", out, "--angle-reference", angle])
    check(digest(study) == before, "the source study is untouched")
    figures = ["fig2.png", "fig3a_ratio2_q.png", "fig3a_ratio2_q_excess.png", "fig3b_ratio0.5_q.png",
               "fig3b_ratio0.5_q_excess.png", "front.png", "c_large.png", "angle_of_repose.png", "fig4.png"]
    ratios = [0.25, 0.5, 0.75, 1.0, 1.5, 2.0, 2.5, 3.0]
    doc = check_outputs(out, ratios, [2 if r in (0.5, 2.0) else 1 for r in ratios], 121, 14, figures)
    check(len(list((out / "runs").rglob("snapshot-*.h5"))) == 3, "the three Fig. 4 snapshots are copied, nothing more")
    items = {i["id"]: i for i in doc["items"]}
    dt = truth["sample_interval"]

    # Fig. 2 and the regions. The design's noise-free plateau values: the noise on q (+-0.005,
    # clipped at the floor) shifts them by at most 0.005.
    for r, v in truth["q_excess_inf"].items():
        check(near(items[f"fig2.q_excess_inf@{float(r):g}"]["value"], v, 0.005), f"q_excess_inf at {r} = {v:.4f} +- 0.005")
    b = items["boundary.q_excess_inf"]
    check(near(b["value"], truth["boundary"], 0.01) and b["bracket"] == [0.75, 1.0],
          f"boundary {b['value']:.4f} within 0.01 of {truth['boundary']:.4f}, between 0.75 and 1")
    check(items["least_segregation.q_excess_inf"]["value"] == truth["least_segregation"], "least segregation at 0.5")
    check(items["region_a.peak_ratio"]["value"] == truth["largest_segregation"], "region A peaks at 2")
    for i in ("region_a.rises_to_2", "region_a.falls_after_2", "region_b.near_zero@0.5", "boundary.q_excess_inf",
              "least_segregation.q_excess_inf", "rise.later_further", "wave.start", "wave.direction", "wave.arrival",
              "wave.dissolves", "wave.right_half", "fig4.core_near_interface_1.3", "fig4.no_large_at_surface_1.3",
              "fig4.core_extends_10.3", "fig4.dissolves_where_it_was_10.3", "fig4.no_core_30.5"):
        check(items[i]["verdict"] == "agrees", f"{i}: agrees, as built")
    check(items["region_b.near_zero@0.25"]["verdict"] == "differs", "region_b.near_zero@0.25: differs (built with 0.05 left)")
    # The plateau's drift. Region A: the slowest slice (|z| = 32.5 mm, reached at 16.25 s) is within
    # P exp(-(40 - 16.25) / 4) = 0.0026 P of its plateau at 40 s: any change across the window
    # below 0.002 in q_excess, which the noise (+-0.005 per sample) cannot tell from zero. Region B
    # at 0.5 and 0.75: the wave fades inside the window by design (from 40.0 s and 35.0 s with
    # 2.9 s): a fall beyond 2 u.
    for r in (1.0, 1.5, 2.0, 2.5, 3.0):
        d = items[f"plateau.drift@{r:g}"]
        check(abs(d["value"]) < 0.002 and d["verdict"] == "agrees", f"ratio {r:g}: a plateau ({d['value']:+.5f} +- {d['uncertainty']:.5f})")
    for r in (0.5, 0.75):
        d = items[f"plateau.drift@{r:g}"]
        check(d["value"] < 0 and d["verdict"] == "differs", f"ratio {r:g}: the fading wave drifts ({d['value']:+.4f} +- {d['uncertainty']:.4f})")

    # The end slices' split: 12 interior slices and the two at the caps make up q_excess_inf (the
    # database's own plateau, db/analysis.cpp) to rounding: the same window, the same samples.
    for row in doc["tables"]["end_slices"]:
        whole = items[f"fig2.q_excess_inf@{row['ratio']:g}"]["value"]
        parts = (12 * row["interior"] + row["low_cap"] + row["high_cap"]) / 14
        check(near(parts, whole, 1e-12), f"ratio {row['ratio']:g}: interior and end slices make up q_excess_inf ({whole:.6f})")
    check(sorted(r for r in (i.get("ratio") for i in items.values() if i["id"].startswith("region_b.interior@"))) ==
          [0.25, 0.5, 0.75] and all(items[f"region_b.interior@{r:g}"]["verdict"] == "reported" for r in (0.25, 0.5, 0.75)),
          "region_b.interior: reported at every ratio below 0.8")

    # Ratio 2: every slice's time to 90 % (and 50 %) of its plateau within one sample interval.
    rise = doc["tables"]["rise"]["q"]
    for run_ in rise:
        t90 = [s["t90"] for s in run_["slices"]]
        t50 = [s["t50"] for s in run_["slices"]]
        check(all(near(a, b, dt) for a, b in zip(t90, truth["rise"]["t90"])) and
              all(near(a, b, dt) for a, b in zip(t50, truth["rise"]["t50"])),
              f"replica {run_['replica']}: t90 and t50 of every slice within {dt} s of d_k + tau ln 10 (ln 2)")
    check(near(items["rise.t90_max"]["value"], max(truth["rise"]["t90"]), dt), "the last slice saturates as built")
    check(near(items["rise.later_further"]["value"], truth["rise"]["t50_per_distance"], 0.05 * truth["rise"]["t50_per_distance"]),
          f"t50 later by {items['rise.later_further']['value']:.1f} s/m with |z| (built: 500, +-5 %)")

    # Ratio 0.5: the wave. Times are sample times: the first sample at or after the built crossing.
    w = truth["wave"]
    runs = {r["replica"]: r["small"] for r in doc["tables"]["wave"]["runs"]}
    for rep, s in runs.items():
        check(w["start"] < s["start_time"] <= w["start"] + dt and near(s["start_z"], w["start_z"], 1e-9),
              f"replica {rep}: the wave starts at {s['start_time']} s in the interface slice (built {w['start']} s)")
        check(w["arrival"] < s["arrival_time"] <= w["arrival"] + dt,
              f"replica {rep}: arrival {s['arrival_time']} s, built {w['arrival']} s, within one sample interval")
        check(w["dissolved"] < s["dissolved_time"] <= w["dissolved"] + dt,
              f"replica {rep}: dissolved from {s['dissolved_time']} s on (built {w['dissolved']:.2f} s)")
        check(near(s["edge_speed"], w["speed"], 0.03 * abs(w["speed"])),
              f"replica {rep}: edge speed {s['edge_speed'] * 1e3:.4f} mm/s (built {w['speed'] * 1e3:.4f}, +-3 %)")
        recorded = s["recorded_arrival_time"]
        check((recorded is not None) == w["recorded_front_arrives"][rep],
              f"replica {rep}: the recorded front {'arrives' if w['recorded_front_arrives'][rep] else 'loses the detached wave'}")
    check(all(r["large"]["significant_share"] == 0 for r in doc["tables"]["wave"]["runs"]), "no wave in the right half")
    check(all(near(s["track_end_time"], s["arrival_time"], 1e-12) for s in runs.values()),
          "a wave that never vanishes: its track ends where it arrives")
    wave_gaps(study, runs, dt)

    # The angle of repose: the design's mean per ratio (noise +-0.5 degree over 41 samples).
    for a in doc["tables"]["angle_of_repose"]:
        check(near(a["mean"], truth["angle_of_repose"][f"{a['ratio']:g}"], 0.15), f"angle at {a['ratio']:g} within 0.15 degree")

    same_bed, mean_angle = items["angle_of_repose.same_bed"], items["angle_of_repose.mean"]
    check(near(same_bed["value"], 0.5, 1e-12) and near(same_bed["uncertainty"], math.hypot(0.2, 0.2), 1e-12)
          and same_bed["verdict"] == "agrees", "same bed: 30.0 - 29.5 = 0.5 within 2 x 0.28 degree: agrees")
    check(mean_angle["paper_value"] == 29.5 and "angle_side_by_side.json" in mean_angle["criterion"],
          "the angle is judged against the side-by-side LAMMPS value")
    check((out / "angle_side_by_side.json").read_text() == angle.read_text(), "the reference is copied into the output")

    # Fig. 4.
    f4 = doc["tables"]["fig4"]["runs"][0]
    check([f4["rows"][k]["requested_time"] for k in range(3)] == [1.3, 10.3, 30.5] and
          all(near(f4["rows"][k]["snapshot_time"], t, 1e-9) for k, t in enumerate((1.3, 10.3, 30.5))),
          "Fig. 4 rows: the snapshots at 1.3, 10.3, 30.5 s")
    for k, t in enumerate(("1.3", "10.3", "30.5")):
        s, want = f4["summary"][k], truth["fig4"][t]
        check([p["core"] for p in s["panels"]] == want["core_at"], f"t = {t} s: cores in (a)-(c) as built {want['core_at']}")
        check(all(near(p["z"], z, 1e-9) for p, z in zip(s["panels"], truth["fig4"]["z"])),
              f"t = {t} s: the panels are the slices holding -3/4, -1/2, -1/4 of L/2")
        far, nearer = s["core_far"], s["core_near"]
        check((want["core_far"] is None and far is None) or near(far, want["core_far"], 1e-9),
              f"t = {t} s: the core reaches {far} (built {want['core_far']})")
        check((want["core_near"] is None and nearer is None) or near(nearer, want["core_near"], 1e-9),
              f"t = {t} s: the core starts at {nearer} (built {want['core_near']})")
    # The interface slice [-5, 0] has a core exactly where the design's core reaches z = 0.
    built = [truth["fig4"][t]["core_near"] is not None and near(truth["fig4"][t]["core_near"], 0.0, 1e-12)
             for t in ("1.3", "10.3", "30.5")]
    check(items["fig4.interface_slice_core"]["value"] == built and items["fig4.interface_slice_core"]["verdict"] == "reported",
          f"the interface slice's core at 1.3, 10.3, 30.5 s as built: {built}")
    check(items["fig4.no_large_at_surface_1.3"]["value"] == 0 and items["fig4.no_large_at_surface_1.3"]["large_in_top"] == 0,
          "t = 1.3 s: no large sphere in the top layer of the small half, as built")

    # Regeneration from the output directory alone, byte for byte; then in place.
    out2 = work / "again"
    run([out, "--out", out2, "--no-figures"])
    same = [n for n in digest(out) if n.endswith((".csv", ".json")) and n != "manifest.json"]
    a, b = digest(out), digest(out2)
    check(all(a[n] == b.get(n) for n in same), f"regenerated from {out.name}/ alone: {len(same)} CSV and JSON files byte for byte")
    run([out, "--out", out, "--no-figures"])
    c = digest(out)
    check(all(a[n] == c.get(n) for n in a if n != "manifest.json"), "regenerated in place: every file as it was")

    # Without a reference (none given, none committed, or 'none'): against 28 degree, no same-bed item.
    run([study, "--out", work / "no-angle", "--no-figures", "--angle-reference", "none"])
    plain = {i["id"]: i for i in json.loads((work / "no-angle" / "comparison.json").read_text())["items"]}
    check(plain["angle_of_repose.mean"]["paper_value"] == 28.0 and "angle_of_repose.same_bed" not in plain
          and not (work / "no-angle" / "angle_side_by_side.json").exists(), "--angle-reference none: against 28 degree")

    # Refusals: a target the pipeline did not write, a source that is none, schema 1, a failure half-way.
    before = digest(study)
    (work / "bad-angle.json").write_text(json.dumps({"lammps": {"mean_deg": "thirty"}}))
    res = run([study, "--out", work / "bad-angle-out", "--angle-reference", work / "bad-angle.json"], want_ok=False)
    check("lammps.mean_deg = \"thirty\": not a number" in res.stderr and not (work / "bad-angle-out").exists(),
          "a reference that is not a side-by-side summary is refused, naming the key, and nothing is written")
    res = run([study, "--out", study], want_ok=False)
    check(res.returncode != 0 and "output directory" in res.stderr and digest(study) == before,
          f"refuses to write into a study's output directory, which stays untouched ({res.stderr.strip()})")
    res = run([work / "study" / "runs", "--out", work / "x"], want_ok=False)
    check(res.returncode != 0 and "holds no results.sqlite" in res.stderr and not (work / "x").exists(),
          f"a directory without a database: {res.stderr.strip()}")
    res = run([source / "tests" / "db" / "data" / "schema1-tiny.sqlite", "--out", work / "x"], want_ok=False)
    check(res.returncode != 0 and "schema 1" in res.stderr and not (work / "x").exists(), f"schema 1: {res.stderr.strip()}")
    before = digest(out)
    res = subprocess.run([sys.executable, str(pipeline), str(study), "--out", str(out), "--study", str(work / "no-study")],
                         capture_output=True, text=True)
    check(res.returncode != 0 and digest(out) == before and not list(work.glob(".paper.staging-*")),
          f"a failure half-way leaves the results as they were and no staging directory ({res.stderr.strip()[:80]})")


def tiny_study():
    d = work / "tiny"
    d.mkdir(parents=True)
    # Snapshots for Fig. 4 at three times of the tiny run, written by the worker as the sweep asks.
    text = (source / "examples" / "tiny.toml").read_text().replace(
        "[run]\n", "[run]\nsnapshot_times = [0.01, 0.03, 0.05]\nsnapshot_ratios = [0.5]\n")
    (d / "tiny.toml").write_text(text)
    env = dict(os.environ, OMP_NUM_THREADS="1")
    res = subprocess.run([study_bin, "run", str(d / "tiny.toml")], capture_output=True, text=True, env=env)
    if not check(res.returncode == 0, "the tiny study runs"):
        print(res.stdout, res.stderr)
        return
    # The sweep drops ratio 1: its run stays in the database, and the pipeline leaves it out.
    (d / "tiny.toml").write_text(text.replace("density_ratio = [0.5, 1.0, 2.0]", "density_ratio = [0.5, 2.0]"))
    out = d / "paper"
    res = run([d / "tiny.toml", "--out", out, "--fig4-times", "0.01", "0.03", "0.05"])
    check("left out 1 runs" in res.stdout, f"the run the sweep no longer has is left out ({res.stdout.strip()})")
    doc = check_outputs(out, [0.5, 2.0], [1, 1], 11, 4, ["fig2.png", "fig3a_ratio2_q.png", "fig3b_ratio0.5_q_excess.png",
                                                         "front.png", "c_large.png", "angle_of_repose.png", "fig4.png"])
    check(len(list((out / "runs").rglob("snapshot-*.h5"))) == 3 and len(list((out / "runs").rglob("params.txt"))) == 1,
          "the worker's three snapshots and their params.txt are copied")
    f4 = doc["tables"]["fig4"]["runs"][0]
    check(all(near(r["snapshot_time"], t, 1e-5) for r, t in zip(f4["rows"], (0.01, 0.03, 0.05))) and len(f4["rows"]) == 3,
          "Fig. 4 from the worker's snapshots at 0.01, 0.03, 0.05 s (whole steps)")
    check(rows(out / "fig4_sections.csv")[0][:3] == ["replica", "t", "slice"] and len(rows(out / "fig4_sections.csv")) == 1 + 3 * 2,
          "fig4_sections.csv: the two small-half slices of each snapshot")
    check({i["id"] for i in doc["items"]} >= {"fig4.core_near_interface_1.3", "fig4.no_large_at_surface_1.3", "fig4.no_core_30.5"},
          "Fig. 4's items from real snapshots")
    # The settled beds (t = 0 samples) of the sweep's two runs: inside the drum, an interface, and
    # the threshold of tiny.toml's criterion: 0.03 x sqrt(9.81 m/s^2 x 2 mm), whatever the density.
    beds = doc["tables"]["settled_bed"]
    check(sorted(b["ratio"] for b in beds) == [0.5, 2.0], "a settled bed per done run of the sweep")
    check(all(-10 < b["bed_height_mm"] < 10 and 0 < b["interface_width_mm"] < 20 and b["speed_from_energy"] > 0 and
              near(b["settle_threshold"], 0.03 * math.sqrt(9.81 * 0.002), 1e-12) for b in beds),
          "each bed: height inside the 10 mm drum, an interface narrower than the drum, residual motion, the threshold")
    items = {i["id"]: i for i in doc["items"]}
    check(near(items["settled_bed.height"]["value"], sum(b["bed_height_mm"] for b in beds) / 2, 1e-12) and
          items["settled_bed.height"]["verdict"] == "reported", "settled_bed.height: the mean over the runs, reported")
    res = run([d / "tiny.toml", "--out", d / "paper-default"])
    check("skipped fig4.png" in res.stdout, "no snapshots near the paper's times: Fig. 4 skipped, and said so")
    skipped = json.loads((d / "paper-default" / "manifest.json").read_text())["skipped"]
    check([s["name"] for s in skipped] == ["fig4.png"], "the manifest says what was skipped")
    check(all(i["verdict"] in ("agrees", "differs", "inconclusive", "no data", "reported") for i in doc["items"]),
          "every item of a real (if far too short) study has a verdict")


shutil.rmtree(work, ignore_errors=True)
work.mkdir(parents=True)
tiny_study() if tiny else synthetic()
print(f"{len(failures)} failures")
sys.exit(1 if failures else 0)
