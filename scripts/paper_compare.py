#!/usr/bin/python3
"""The numbers docs/results.md sets against the paper (Dury & Ristow 1999), point by point,
computed from a segwave results database and, for Fig. 4, from the snapshots of a ratio-0.5 run:
comparison.json (every item with the paper's statement, its value, uncertainty, the criterion of
its verdict and its definition, plus the tables behind them), comparison.csv (one row per item),
comparison.md (the same as a markdown table), wave_track.csv and fig4_sections.csv. Every definition is in docs/results-method.md; the code below follows it section by
section.

usage: paper_compare.py RESULTS [--out DIR] [--study PATH] [--wave-ratio 0.5] [--rise-ratio 2]

RESULTS is a results.sqlite or a directory holding one (a study's output directory, or a copy
such as results/paper/); the run directories, for the snapshots, are RESULTS_DIR/runs/<key>/.
"""
import argparse
import csv
import io
import json
import math
import os
import pathlib
import subprocess

from segwave_results import fail, has_column, open_results, plateau_table, profile_arrays, run_params, runs_at, sample_arrays

# ---- the criteria of the verdicts (docs/results-method.md, "Verdicts") ------------------------
NEAR_ZERO = 0.05      # q_excess_inf at or below this is "near zero" (region B)
ABOUT = 0.25          # "about X" agrees within 25 % of X, widened by two uncertainties
SIGNIFICANT = 2.0     # a difference, slope or speed counts when beyond 2 uncertainties
PRONOUNCED = 0.5      # a wave is pronounced when its amplitude is at least half the small half's
WAVE_GAP = 1.0        # [s] a wave missing for longer (and for more than one sample) has ended: its track stops
SURFACE_SHARE = 0.2   # "no large particles at the surface": top-layer share <= 1/5 of the core's
CORE_MARGIN = 3.0     # a core of large spheres: contrast beyond 3 spreads of its shuffled null ...
CORE_MIN_SHARE = 0.05  # ... and at least 5 % large volume in the core region
CORE_SHUFFLES = 200   # relabellings of a cross-section for that null
SNAPSHOT_TOLERANCE = 0.25  # [s] a snapshot stands for a paper time when this close to it
LAMMPS_ANGLE = 28.0   # [degree] the paper's model in LAMMPS (design/PHYSICS.md), when no side-by-side run is given
ANGLE_TOLERANCE = 2.0  # [degree]
PAPER_TIMES = (1.3, 10.3, 30.5)  # [s] the rows of Fig. 4
BOUNDARY_DRAWS = 4000  # Monte Carlo draws for the boundary's uncertainty
PLATEAUS = ("q_inf", "q_excess_inf", "q_floor_inf", "mixing_index_inf", "mixing_index_drum_inf")

nan = float("nan")


def finite(x):
    return x is not None and isinstance(x, (int, float)) and math.isfinite(x)


def clean(x):
    """JSON-safe: NaN and infinities as None, numpy scalars as Python numbers, recursively."""
    import numpy as np
    if isinstance(x, dict):
        return {k: clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [clean(v) for v in x]
    if isinstance(x, np.ndarray):
        return [clean(v) for v in x.tolist()]
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(x) else None
    return x


def mean(values):
    v = [x for x in values if finite(x)]
    return sum(v) / len(v) if v else nan


def sd(values):
    v = [x for x in values if finite(x)]
    if len(v) < 2:
        return nan
    m = sum(v) / len(v)
    return math.sqrt(sum((x - m) ** 2 for x in v) / (len(v) - 1))


def combine_times(values, interval):
    """Replicas of a time read at sample resolution: mean, and u = sqrt(se_between^2 + interval^2 / 12)."""
    v = [x for x in values if finite(x)]
    if not v:
        return nan, nan
    between = sd(v) / math.sqrt(len(v)) if len(v) >= 2 else 0.0
    return mean(v), math.sqrt(between ** 2 + interval ** 2 / 12.0)


def combine_estimates(values, errors):
    """Replicas of an estimate with its own error: mean, u = max(sqrt(sum e^2) / n, sd / sqrt(n))."""
    pairs = [(v, e) for v, e in zip(values, errors) if finite(v)]
    if not pairs:
        return nan, nan
    n = len(pairs)
    es = [e for _, e in pairs if finite(e)]
    within = math.sqrt(sum(e * e for e in es)) / n if es else nan
    between = sd([v for v, _ in pairs]) / math.sqrt(n) if n >= 2 else nan
    u = max((x for x in (within, between) if finite(x)), default=nan)
    return mean([v for v, _ in pairs]), u


def about(value, target, u):
    """Verdict of "about target" (within ABOUT of it, widened by SIGNIFICANT uncertainties)."""
    if not finite(value):
        return "no data"
    slack = ABOUT * abs(target) + (SIGNIFICANT * u if finite(u) else 0.0)
    return "agrees" if abs(value - target) <= slack else "differs"


def sign_verdict(value, u, want_positive):
    """agrees: the sign wanted, beyond SIGNIFICANT u; differs: the other sign beyond it; else inconclusive."""
    if not finite(value):
        return "no data"
    s = value if want_positive else -value
    m = SIGNIFICANT * (u if finite(u) else 0.0)
    return "agrees" if s > m else "differs" if s < -m else "inconclusive"


def line_fit(x, y):
    """Least-squares slope of y on x, its standard error, and Spearman's rank correlation."""
    import numpy as np
    x, y = np.asarray(x, float), np.asarray(y, float)
    ok = np.isfinite(x) & np.isfinite(y)
    x, y = x[ok], y[ok]
    if len(x) < 3 or np.ptp(x) == 0:
        return nan, nan, nan
    xm, ym = x.mean(), y.mean()
    sxx = ((x - xm) ** 2).sum()
    slope = ((x - xm) * (y - ym)).sum() / sxx
    resid = y - ym - slope * (x - xm)
    se = math.sqrt((resid ** 2).sum() / (len(x) - 2) / sxx)
    rx, ry = np.argsort(np.argsort(x)), np.argsort(np.argsort(y))
    rho = float(np.corrcoef(rx, ry)[0, 1]) if np.ptp(rx) and np.ptp(ry) else nan
    return float(slope), se, rho


def window_mask(t, start, end):
    """Samples in the plateau window, as db/analysis.cpp: within 1 % of the smallest spacing."""
    import numpy as np
    t = np.asarray(t, float)
    spacing = np.diff(t)
    tol = 0.01 * spacing[spacing > 0].min() if (spacing > 0).any() else 0.0
    hi = end if finite(end) else math.inf
    return (t >= start - tol) & (t <= hi + tol)


def blocks_of(n):
    """The blocks of db/analysis.cpp's block average over n samples: B = floor(sqrt(n)) of them,
    equally long, the leftover dropped first; [(start, end)] index ranges."""
    blocks = int(math.floor(math.sqrt(n)))
    per = n // blocks
    first = n - blocks * per
    return [(first + b * per, first + (b + 1) * per) for b in range(blocks)]


def block_error(values):
    """The block-averaged standard error of db/analysis.cpp (blocks_of)."""
    v = [x for x in values if finite(x)]
    if len(v) < 4:
        return nan
    means = [sum(v[a:b]) / (b - a) for a, b in blocks_of(len(v))]
    return sd(means) / math.sqrt(len(means))


def run_window(study, key, t):
    """The samples of a run's q_inf window (its summary's), or None without one."""
    s = study.summary(key)
    if len(t) == 0 or s.get("window_start") is None:
        return None
    return window_mask(t, s["window_start"], s["window_end"] if s.get("window_end") is not None else math.inf)


class Item:
    """One row of the comparison: the paper's statement against segwave's number."""

    def __init__(self, id, statement, paper, value, u, unit, verdict, criterion, definition, **extra):
        self.d = {"id": id, "paper_statement": statement, "paper_value": paper, "value": value, "uncertainty": u,
                  "unit": unit, "verdict": verdict, "criterion": criterion, "definition": definition}
        self.d.update(extra)


# ---- the study: runs, plateau means --------------------------------------------------------------

class Study:
    def __init__(self, path):
        p = pathlib.Path(path)
        self.file = p / "results.sqlite" if p.is_dir() else p
        self.root = self.file.parent
        self.db = open_results(str(self.file))
        if not has_column(self.db, "summary", "q_excess_inf"):
            fail(f"{self.file} has no q_excess_inf (a database of schema 1): the comparison needs schema 2")
        self.ratios = [r[0] for r in self.db.execute("SELECT DISTINCT density_ratio FROM runs ORDER BY density_ratio")]
        if not self.ratios:
            fail(f"no runs in {self.file}")

    def done_runs(self, ratio):
        return [k for k, _ in runs_at(self.db, ratio)
                if self.db.execute("SELECT status FROM runs WHERE key = ?", (k,)).fetchone()[0] == "done"]

    def summary(self, key):
        cur = self.db.execute("SELECT * FROM summary WHERE run_key = ?", (key,))
        row = cur.fetchone()
        return dict(zip([c[0] for c in cur.description], row)) if row else {}

    def replica(self, key):
        return self.db.execute("SELECT replica FROM runs WHERE key = ?", (key,)).fetchone()[0]

    def geometry(self, key, n_slices, z):
        """(lo, hi) slice edges, drum length, slice width of a run (its params; else from z)."""
        import numpy as np
        p = run_params(self.db, key)
        try:
            length, width = float(p["drum.length"]), float(p["observe.segregation.slice_width"])
        except (KeyError, ValueError):
            width = float(z[1] - z[0]) if n_slices > 1 else 1.0
            length = n_slices * width
        lo = -length / 2 + width * np.arange(n_slices)
        hi = np.minimum(lo + width, length / 2)
        return lo, hi, length, width

    def front_params(self, key):
        p = run_params(self.db, key)
        return float(p.get("observe.front.margin", 3.0)), float(p.get("observe.front.min_excess", 0.1))


# ---- the profile: significant slices, the wave, the rise -------------------------------------------

def halves(lo, hi):
    """Slice indices of each half from the interface outward: (small half, large half)."""
    small = [i for i in range(len(lo)) if lo[i] < 0]
    large = [i for i in range(len(lo)) if hi[i] > 0]
    return small[::-1], large


def wave_cluster(order, lo, hi, qe, sig, side):
    """The wave of one sample in one half: the contiguous run of significant slices around the
    half's largest significant q_excess. (peak index, outer index, leading edge) or None."""
    cand = [i for i in order if sig[i]]
    if not cand:
        return None
    peak = max(cand, key=lambda i: (qe[i], -order.index(i)))
    pos = order.index(peak)
    a = b = pos
    while a - 1 >= 0 and sig[order[a - 1]]:
        a -= 1
    while b + 1 < len(order) and sig[order[b + 1]]:
        b += 1
    outer = order[b]
    f = min(1.0, qe[outer] / qe[peak]) if qe[peak] > 0 else 1.0
    if side == "small":
        e_in, e_out = min(hi[outer], 0.0), lo[outer]
        edge = e_in - f * (e_in - e_out)
    else:
        e_in, e_out = max(lo[outer], 0.0), hi[outer]
        edge = e_in + f * (e_out - e_in)
    return peak, outer, edge, order[a]


def track_end(t, present, start, gap, interval):
    """The last sample of the wave's track: from `start`, samples with a wave where no two
    successive ones lie more than `gap` apart (the samples between them have none: the 3-sigma test
    of a fading wave misses a sample now and then); half a sample interval of slack for the sample
    times' rounding to whole steps. None without a start."""
    if start is None:
        return None
    slack = 0.5 * interval if finite(interval) else 0.0
    last = start
    for i in range(start + 1, len(t)):
        if present[i]:
            if t[i] - t[last] > gap + slack:
                break
            last = i
    return last


def run_wave(study, key, interval):
    """The wave of one run in both halves (docs/results-method.md, "The wave")."""
    import numpy as np
    t, z, p = profile_arrays(study.db, key, ("q", "q_floor", "q_floor_sd", "q_excess"))
    if len(t) == 0 or len(z) == 0:
        return None
    lo, hi, length, width = study.geometry(key, len(z), z)
    margin, min_excess = study.front_params(key)
    q, fl, fsd, qe = (np.nan_to_num(p[c]) for c in ("q", "q_floor", "q_floor_sd", "q_excess"))
    sig = (q > fl + margin * fsd) & (qe >= min_excess)
    s = study.summary(key)
    w_start = s.get("window_start", t[-1] * 2 / 3)
    w_end = s.get("window_end")
    in_window = window_mask(t, w_start if w_start is not None else 0.0, w_end if w_end is not None else math.inf)
    small, large = halves(lo, hi)
    out = {"run_key": key, "replica": study.replica(key)}
    for side, order in (("small", small), ("large", large)):
        end_slice = order[-1]
        clusters = [wave_cluster(order, lo, hi, qe[i], sig[i], side) for i in range(len(t))]
        any_sig = np.array([c is not None for c in clusters])
        amp = qe[:, order].mean(axis=1)
        start = int(np.argmax(any_sig)) if any_sig.any() else None
        # The wave's track: from its start while it does not vanish for longer than the gap; it
        # arrives when a wave of its track includes the end slice. A wave that has vanished and a
        # significant end slice later (a flicker of what is left) is no arrival: that one is
        # reported as end_slice_wave (the first sample with any wave including the end slice).
        gap = max(WAVE_GAP, 2 * interval) if finite(interval) else WAVE_GAP
        track_last = track_end(t, any_sig, start, gap, interval)
        arrival = next((i for i in range(start, track_last + 1) if clusters[i] is not None and clusters[i][1] == end_slice),
                       None) if start is not None else None
        end_wave = next((i for i, c in enumerate(clusters) if c is not None and c[1] == end_slice), None)
        end_sig = next((i for i in range(len(t)) if sig[i][end_slice]), None)  # whatever wave it belongs to
        in_track = [i for i in range(start, (arrival if arrival is not None else track_last) + 1)
                    if clusters[i] is not None] if start is not None else []
        reach = (min if side == "small" else max)(clusters[i][2] for i in in_track) if in_track else nan
        # Speed: the leading edge (and the peak) against time from the start to the arrival (or
        # the track's end), over the samples whose wave spans two slices or more (within its only
        # slice the edge is the slice's outer boundary whatever the tongue's length).
        stop = arrival if arrival is not None else track_last
        idx = [i for i in range(start, stop + 1)
               if clusters[i] is not None and clusters[i][1] != clusters[i][3]] if start is not None else []
        edge_slope, edge_se, _ = line_fit([t[i] for i in idx], [clusters[i][2] for i in idx])
        peak_slope, peak_se, _ = line_fit([t[i] for i in idx], [z[clusters[i][0]] for i in idx])
        # Dissolved: the first sample after the arrival (or after the largest amplitude) from which
        # on no slice of the half is significant; None while one still is at the last sample.
        after = arrival if arrival is not None else (int(np.nanargmax(amp)) if np.isfinite(amp).any() else 0)
        dissolved = None
        if not any_sig[-1]:
            last = int(np.flatnonzero(any_sig)[-1]) if any_sig.any() else -1
            if last + 1 > after:
                dissolved = float(t[last + 1])
        first = [int(i) for i in order if sig[start][i]] if start is not None else []
        a_max = float(np.nanmax(amp)) if len(amp) else nan
        out[side] = {
            "start_time": float(t[start]) if start is not None else nan,
            "start_slices_z": [float(z[i]) for i in first],
            "start_at_interface": bool(first and first[0] == order[0]) if start is not None else None,
            "start_z": float(z[first[0]]) if first else nan,
            "arrival_time": float(t[arrival]) if arrival is not None else nan,
            "track_end_time": float(t[arrival if arrival is not None else track_last]) if start is not None else nan,
            "reach": float(reach),
            "cap_z": float(lo[end_slice] if side == "small" else hi[end_slice]),
            "end_slice_wave": float(t[end_wave]) if end_wave is not None else nan,
            "end_slice_first_significant": float(t[end_sig]) if end_sig is not None else nan,
            "edge_speed": edge_slope, "edge_speed_se": edge_se,
            "peak_speed": peak_slope, "peak_speed_se": peak_se,
            "speed_samples": len(idx),
            "dissolved_time": dissolved if dissolved is not None else nan,
            "last_wave_time": float(t[np.flatnonzero(any_sig)[-1]]) if any_sig.any() else nan,
            "amplitude_max": a_max,
            "amplitude_max_time": float(t[int(np.nanargmax(amp))]) if np.isfinite(amp).any() else nan,
            "amplitude_final": float(np.nanmean(amp[in_window])) if in_window.any() else nan,
            "significant_share": float(sig[1:, order].mean()) if len(t) > 1 else nan,
            "recorded_arrival_time": s.get("front_arrival_time" if side == "small" else "front_high_arrival_time"),
            "track": [(float(t[i]), clusters[i][2] if clusters[i] else nan,
                       float(z[clusters[i][0]]) if clusters[i] else nan, float(amp[i])) for i in range(len(t))],
        }
        if out[side]["recorded_arrival_time"] is None:
            out[side]["recorded_arrival_time"] = nan
    return out


def plateau_drift(study, key, column):
    """The change of a per-sample observable across its run's q_inf window: the least-squares
    slope through the window's block means (the blocks of block_error: floor(sqrt(n)) of them,
    the leftover dropped first, so that the samples' correlation in time stays inside a block)
    times the window's length. (change, its standard error, blocks); NaN without a window."""
    import numpy as np
    t, cols = sample_arrays(study.db, key, (column,))
    mask = run_window(study, key, t)
    if mask is None:
        return nan, nan, 0
    tw, yw = t[mask], cols[column][mask]
    ok = np.isfinite(yw)
    tw, yw = tw[ok], yw[ok]
    if len(tw) < 9:
        return nan, nan, 0
    blocks = blocks_of(len(tw))
    slope, se, _ = line_fit([float(tw[a:b].mean()) for a, b in blocks], [float(yw[a:b].mean()) for a, b in blocks])
    span = float(tw[-1] - tw[0])
    return slope * span, se * span, len(blocks)


def end_slice_split(study, key):
    """q_excess's plateau mean of one run over the two end slices (at the caps) and over the slices
    between them: {"interior": (mean, block se), "low_cap": ..., "high_cap": ...}; None without a
    window. The same window and block error as q_excess_inf (db/analysis.cpp)."""
    import numpy as np
    t, z, p = profile_arrays(study.db, key, ("q_excess",))
    mask = run_window(study, key, t)
    if mask is None or len(z) < 3:
        return None
    qe = p["q_excess"][mask]
    out = {}
    for name, series in (("interior", np.nanmean(qe[:, 1:-1], axis=1)), ("low_cap", qe[:, 0]), ("high_cap", qe[:, -1])):
        v = [float(x) for x in series]
        out[name] = (mean(v), block_error(v))
    return out


def first_crossing(t, y, level):
    """First time y reaches level, interpolated linearly with the sample before; NaN if never."""
    import numpy as np
    hit = np.flatnonzero(np.asarray(y) >= level)
    if len(hit) == 0:
        return nan
    i = int(hit[0])
    if i == 0:
        return float(t[0])
    y0, y1 = y[i - 1], y[i]
    return float(t[i - 1] + (level - y0) / (y1 - y0) * (t[i] - t[i - 1])) if y1 != y0 else float(t[i])


def run_rise(study, key, column):
    """Per slice: plateau P, times to 10/50/90 % of P; the slope of t50 against |z| (docs, "The rise")."""
    import numpy as np
    t, z, p = profile_arrays(study.db, key, (column,))
    if len(t) == 0:
        return None
    y = np.nan_to_num(p[column])
    s = study.summary(key)
    mask = window_mask(t, s.get("window_start") or 0.0, s.get("window_end") if s.get("window_end") is not None else math.inf)
    rows = []
    for k in range(len(z)):
        plateau = float(y[mask, k].mean()) if mask.any() else nan
        risen = finite(plateau) and plateau > NEAR_ZERO
        rows.append({"z": float(z[k]), "plateau": plateau,
                     "t10": first_crossing(t, y[:, k], 0.1 * plateau) if risen else nan,
                     "t50": first_crossing(t, y[:, k], 0.5 * plateau) if risen else nan,
                     "t90": first_crossing(t, y[:, k], 0.9 * plateau) if risen else nan})
    slope, se, rho = line_fit([abs(r["z"]) for r in rows], [r["t50"] for r in rows])
    halves_fit = {}
    for name, sel in (("small", lambda r: r["z"] < 0), ("large", lambda r: r["z"] > 0)):
        part = [r for r in rows if sel(r)]
        halves_fit[name] = line_fit([abs(r["z"]) for r in part], [r["t50"] for r in part])[:2]
    mean_col = "q_mean" if column == "q" else "q_excess_mean"
    ts, sm = sample_arrays(study.db, key, (mean_col,))
    m = sm[mean_col]
    plateau_mean = float(np.nanmean(m[window_mask(ts, s.get("window_start") or 0.0, s.get("window_end") if s.get("window_end") is not None else math.inf)]))
    t90s = [r["t90"] for r in rows if finite(r["t90"])]
    return {"run_key": key, "replica": study.replica(key), "slices": rows,
            "t90_max": max(t90s) if t90s else nan, "t90_mean": mean(t90s),
            "rise_duration_mean": mean([r["t90"] - r["t10"] for r in rows]),
            "t90_drum_mean": first_crossing(ts, np.nan_to_num(m), 0.9 * plateau_mean) if plateau_mean > NEAR_ZERO else nan,
            "t50_per_distance": slope, "t50_per_distance_se": se, "t50_rank_correlation": rho,
            "t50_per_distance_small_half": halves_fit["small"][0], "t50_per_distance_large_half": halves_fit["large"][0],
            "slices_risen": len(t90s)}


def angle_plateau(study, key):
    """Mean angle of repose of a run over its plateau window, with sd and block standard error."""
    s = study.summary(key)
    t, v = sample_arrays(study.db, key, ("angle_of_repose",))
    a = v["angle_of_repose"]
    mask = window_mask(t, s.get("window_start") or 0.0, s.get("window_end") if s.get("window_end") is not None else math.inf)
    vals = [float(x) for x in a[mask] if math.isfinite(x)]
    return mean(vals), sd(vals), block_error(vals), len(vals)


# ---- Fig. 4: cross-sections from snapshots ---------------------------------------------------------

def snapshot_files(run_dir):
    d = pathlib.Path(run_dir) / "snapshots"
    if not d.is_dir():
        return []
    return sorted(p for p in d.iterdir() if p.name.startswith("snapshot-") and p.suffix == ".h5")


def fig4_snapshots(study, ratio, times=PAPER_TIMES):
    """{key: [(row, requested time, snapshot path, its time)]} of the runs at the ratio with
    snapshots near the requested times (the paper's, by default): within SNAPSHOT_TOLERANCE and
    half the smallest gap between the times."""
    import h5py
    requested = list(times)
    gaps = [b - a for a, b in zip(sorted(requested), sorted(requested)[1:])]
    tolerance = min([SNAPSHOT_TOLERANCE] + [g / 2 for g in gaps])
    out = {}
    for key, _ in runs_at(study.db, ratio):
        files = snapshot_files(study.root / "runs" / key)
        if not files:
            continue
        found = []
        for f in files:
            try:
                with h5py.File(f, "r") as h:
                    found.append((float(h["segwave"].attrs["time"]), f))
            except (OSError, KeyError):
                continue
        chosen = []
        for row, T in enumerate(requested):
            near = min(found, key=lambda x: abs(x[0] - T), default=None)
            if near is not None and abs(near[0] - T) <= tolerance + 1e-9:
                chosen.append((row, T, near[1], near[0]))
        if chosen:
            out[key] = chosen
    return out


def observe(study_bin, file):
    try:
        res = subprocess.run([study_bin, "observe", str(file), "--format", "json"], capture_output=True, text=True)
    except OSError as e:
        fail(f"cannot run {study_bin} ({e}): give the study binary with --study")
    if res.returncode != 0:
        fail(f"{study_bin} observe {file} failed: {res.stderr.strip()}")
    return json.loads(res.stdout)


def cross_section_panels(length, width):
    """Indices of the slices holding z = -3/4, -1/2, -1/4 of L/2 (Fig. 4's columns (a)-(c): far to near)."""
    n = int(math.ceil(length / width - 1e-9))
    return [min(n - 1, int(math.floor((-f * length / 2 + length / 2) / width))) for f in (0.75, 0.5, 0.25)]


def surface_line(obs, omega):
    """The free surface y = b + a x of `study observe` (a > 0 for omega > 0, as the drum leaves it)."""
    angle = obs["summary"].get("angle_of_repose")
    b = obs["summary"].get("bed_height")
    if angle is None or b is None:
        return None
    return math.copysign(math.tan(math.radians(angle)), omega if omega != 0 else 1.0), b


def snapshot_sections(study_bin, file, seed_words, root):
    """Per slice of one snapshot: q etc. from `study observe`, and the core / surface shares."""
    import h5py
    import numpy as np
    obs = observe(study_bin, file)
    with h5py.File(file, "r") as h:
        a = h["segwave"].attrs
        R, L, omega = float(a["drum_radius"]), float(a["drum_length"]), float(a["drum_omega"])
        diameters = [float(v) for v in np.asarray(a["species_diameter"])]
        d_large = diameters[1]
        x = h["particles/all/position/value"][...]
        species = h["particles/all/species/value"][...].astype(int)
        radius = h["particles/all/radius/value"][...]
        step = int(a["step"])
        time = float(a["time"])
    width = float(obs["analysis"]["slice_width"])
    line = surface_line(obs, omega)
    vol = radius ** 3
    r_perp = np.hypot(x[:, 0], x[:, 1])
    if line is None:
        depth = np.full(len(x), np.nan)
    else:
        a_, b_ = line
        depth = (b_ + a_ * x[:, 0] - x[:, 1]) / math.sqrt(1 + a_ * a_)
    top = depth < d_large  # NaN depth: not in the top layer (and not in the core)
    below = depth >= d_large
    core = below & (r_perp < R / 2)
    outer = below & (r_perp >= R / 2)
    n_slices = len(obs["slices"])
    idx = np.clip(np.floor((x[:, 2] + L / 2) / width).astype(int), 0, n_slices - 1)
    # A relabelled particle takes its new species' volume (as the floor's shuffles do).
    unit_volume = (np.asarray(diameters) / 2) ** 3
    rows = []
    for k, srow in enumerate(obs["slices"]):
        m = idx == k
        lab = species[m]
        regions = {"core": core[m], "outer": outer[m], "top": top[m]}

        def share(labels, region):
            """Large-volume share of the region for these labels ([..., n] -> [...]); NaN if empty."""
            v = unit_volume[labels] * region
            total = v.sum(axis=-1)
            return np.where(total > 0, (v * (labels == 1)).sum(axis=-1) / np.where(total > 0, total, 1.0), np.nan)

        c_core = float(share(lab, regions["core"]))
        c_outer = float(share(lab, regions["outer"]))
        c_top = float(share(lab, regions["top"]))
        contrast = c_core - c_outer if finite(c_core) and finite(c_outer) else nan
        z_contrast = nan
        both = (lab == 0).any() and (lab == 1).any()
        if both and finite(contrast):
            rng = np.random.default_rng([seed_words, step, k])
            perm = np.argsort(rng.random((CORE_SHUFFLES, len(lab))), axis=1)
            shuffled = lab[perm]
            null = share(shuffled, regions["core"]) - share(shuffled, regions["outer"])
            null = null[np.isfinite(null)]
            if len(null) > 1 and null.std(ddof=1) > 0:
                z_contrast = float((contrast - null.mean()) / null.std(ddof=1))
        vol_all = vol[m]
        c_slice = float((vol_all * (lab == 1)).sum() / vol_all.sum()) if vol_all.sum() > 0 else nan
        lo = -L / 2 + k * width
        hi = min(lo + width, L / 2)
        lo, hi = (0.0 if abs(e) < 1e-9 * L else e for e in (lo, hi))
        rows.append({"t": time, "slice": k, "z": srow["z"], "lo": lo, "hi": hi,
                     "n_small": int((lab == 0).sum()), "n_large": int((lab == 1).sum()),
                     "n_large_top": int(((lab == 1) & regions["top"]).sum()),
                     "n_large_core": int(((lab == 1) & regions["core"]).sum()),
                     "c_slice": c_slice, "c_core": c_core, "c_outer": c_outer, "c_top": c_top,
                     "core_contrast": contrast, "core_contrast_z": z_contrast,
                     "core": bool(finite(z_contrast) and z_contrast > CORE_MARGIN and finite(c_core) and c_core >= CORE_MIN_SHARE),
                     "q": srow.get("q"), "q_floor": srow.get("q_floor"), "q_excess": srow.get("q_excess"),
                     "c_large": srow.get("c_large")})
    return {"file": os.path.relpath(file, root), "time": time, "step": step, "surface": line, "angle_of_repose": obs["summary"].get("angle_of_repose"),
            "drum_radius": R, "drum_length": L, "slice_width": width, "large_diameter": d_large,
            "slices": rows, "small_half": [r for r in rows if r["lo"] < 0]}


def summarize_section(sec, panels):
    small = sec["small_half"]
    cores = [r for r in small if r["core"]]
    reached = [r for r in small if finite(r["c_slice"]) and r["c_slice"] > CORE_MIN_SHARE]
    vt = lambda rows, key: [r[key] for r in rows]  # noqa: E731
    # Over the slices the large spheres have reached: the mean of the slices' shares (each alike).
    return {"time": sec["time"], "file": sec["file"],
            "core_far": min((r["lo"] for r in cores), default=nan),
            "core_near": max((min(r["hi"], 0.0) for r in cores), default=nan),
            "core_slices": len(cores),
            "panels": [{"letter": None, "z": sec["slices"][k]["z"], "core": sec["slices"][k]["core"],
                        "c_core": sec["slices"][k]["c_core"], "c_top": sec["slices"][k]["c_top"],
                        "c_slice": sec["slices"][k]["c_slice"], "core_contrast_z": sec["slices"][k]["core_contrast_z"],
                        "q_excess": sec["slices"][k]["q_excess"]} for k in panels],
            "top_share_reached": mean(vt(reached, "c_top")), "core_share_reached": mean(vt(reached, "c_core")),
            "slice_share_reached": mean(vt(reached, "c_slice")),
            "large_in_top_reached": sum(r["n_large_top"] for r in reached),
            "large_in_core_reached": sum(r["n_large_core"] for r in reached),
            "slices_reached": len(reached)}


# ---- the comparison ------------------------------------------------------------------------------

def read_angle_reference(path):
    """The summary.json of scripts/angle_side_by_side: segwave and LAMMPS from the same bed, both
    angles by segwave's free-surface fit. Refused, naming the file and key, when it is not one."""
    try:
        doc = json.loads(pathlib.Path(path).read_text())
    except (OSError, ValueError) as e:
        fail(f"--angle-reference {path}: cannot be read as JSON ({e})")
    for code in ("lammps", "segwave"):
        for key in ("mean_deg", "se_deg", "frames"):
            v = (doc.get(code) or {}).get(key) if isinstance(doc, dict) else None
            if not finite(v):
                fail(f"--angle-reference {path}: {code}.{key} = {json.dumps(v)}: not a number; allowed: "
                     "the summary.json that scripts/angle_side_by_side writes")
    return doc


def settled_beds(study):
    """Every done run's settled bed, its sample at t = 0: bed height and interface width (the
    issue's "equally settled bed"), the mean kinetic energy per particle left, and from it the
    speed sqrt(2 E / m) with m the mean particle mass (a bound on the rms translational speed:
    rotation is in E), against the settle criterion's threshold settle_speed_fraction x
    sqrt(g d_small), which does not depend on the densities."""
    rows = []
    for r in study.ratios:
        for key in study.done_runs(r):
            t, v = sample_arrays(study.db, key, ("bed_height", "interface_width", "kinetic_energy"))
            if not len(t) or t[0] != 0:
                continue
            _, _, prof = profile_arrays(study.db, key, ("n_small", "n_large"))
            p = run_params(study.db, key)
            try:
                d_s, d_l = float(p["scene.small.diameter"]), float(p["scene.large.diameter"])
                rho_s, rho_l = float(p["scene.small.density"]), float(p["scene.large.density"])
                threshold = float(p["scene.settle_speed_fraction"]) * math.sqrt(float(p["drum.gravity"]) * d_s)
            except (KeyError, ValueError):
                continue
            n_s, n_l = float(sum(prof["n_small"][0])), float(sum(prof["n_large"][0]))
            m_mean = (n_s * rho_s * d_s ** 3 + n_l * rho_l * d_l ** 3) * math.pi / 6 / (n_s + n_l)
            ke = float(v["kinetic_energy"][0])
            rows.append({"ratio": r, "key": key, "replica": study.replica(key),
                         "bed_height_mm": 1e3 * float(v["bed_height"][0]),
                         "interface_width_mm": 1e3 * float(v["interface_width"][0]),
                         "kinetic_energy_per_particle": ke,
                         "speed_from_energy": math.sqrt(2 * ke / m_mean) if ke >= 0 else nan,
                         "settle_threshold": threshold})
    return rows


def compare(study, study_bin, wave_ratio, rise_ratio, fig4_times=PAPER_TIMES, angle_reference=None):
    """angle_reference: read_angle_reference's dict, or None (the angle against LAMMPS_ANGLE)."""
    items, tables = [], {}
    interval = nan
    key0 = runs_at(study.db, study.ratios[0])[0][0]
    try:
        interval = float(run_params(study.db, key0)["observe.sample_interval"])
    except (KeyError, ValueError):
        t, _ = sample_arrays(study.db, key0, ())
        interval = float(t[1] - t[0]) if len(t) > 1 else nan

    # Fig. 2 per ratio (done runs with a q_inf, as `study query fig2`).
    fig2 = plateau_table(study.db, PLATEAUS)
    tables["fig2"] = fig2
    if not fig2:
        fail(f"no finished run with a q_inf in {study.file} (is the study done? see `study status`)")
    for row in fig2:
        for n in ("q_inf", "q_excess_inf"):
            items.append(Item(f"fig2.{n}@{row['ratio']:g}", "Fig. 2: the final amount of segregation q_inf against the density ratio",
                              None, row[n]["value"], row[n]["u"], "", "reported", "a value of Fig. 2 (no verdict by itself)",
                              f"plateau mean of {'q_mean' if n == 'q_inf' else 'q_excess_mean'} over the run's window, mean over replicas; "
                              "u = max(block standard error combined over replicas, replica spread / sqrt(n))",
                              ratio=row["ratio"], runs=len(row[n]["per_run"]), u_block=row[n]["u_block"],
                              u_replicas=row[n]["u_replicas"], per_run=row[n]["per_run"]))

    def val(r, n):
        row = next((x for x in fig2 if abs(x["ratio"] - r) <= 1e-9 * abs(r)), None)
        return (row[n]["value"], row[n]["u"]) if row else (nan, nan)

    # Region A: rises to about 0.6 at ratio 2, then falls.
    region_a = [x for x in fig2 if x["ratio"] >= 1.0 - 1e-9]
    if region_a:
        peak = max(region_a, key=lambda x: x["q_inf"]["value"] if finite(x["q_inf"]["value"]) else -1)
        items.append(Item("region_a.peak_ratio", "q_inf increases with the ratio until about 2, then decreases", 2.0,
                          peak["ratio"], nan, "", "agrees" if abs(peak["ratio"] - 2.0) < 1e-9 else "differs",
                          "the ratio of the largest q_inf in region A (ratio >= 1) is 2",
                          "argmax over the ratios >= 1 of q_inf"))
        q2, u2 = val(2.0, "q_inf")
        items.append(Item("region_a.q_inf_at_2", "q_inf about 0.6 at ratio 2 (Fig. 2, Fig. 3(a))", 0.6, q2, u2, "",
                          about(q2, 0.6, u2), f"about: within {ABOUT:.0%} of 0.6 widened by {SIGNIFICANT:g} u", "fig2.q_inf@2"))
        qe2, ue2 = val(2.0, "q_excess_inf")
        items.append(Item("region_a.q_excess_inf_at_2", "q_inf about 0.6 at ratio 2, above the noise floor", 0.6, qe2, ue2, "",
                          about(qe2, 0.6, ue2), f"about: within {ABOUT:.0%} of 0.6 widened by {SIGNIFICANT:g} u", "fig2.q_excess_inf@2"))
        rising = [x for x in region_a if x["ratio"] <= 2.0 + 1e-9]
        steps = [(b["ratio"], b["q_inf"]["value"] - a["q_inf"]["value"], math.hypot(a["q_inf"]["u"], b["q_inf"]["u"]))
                 for a, b in zip(rising, rising[1:])]
        if steps:
            worst = min(steps, key=lambda s: s[1] / s[2] if finite(s[2]) and s[2] > 0 else s[1])
            items.append(Item("region_a.rises_to_2", "in region A q_inf increases with the ratio until about 2", "> 0",
                              worst[1], worst[2], "", sign_verdict(worst[1], worst[2], True),
                              f"every step of q_inf between successive ratios in [1, 2] positive beyond {SIGNIFICANT:g} u (the least significant step shown)",
                              "q_inf(r_{i+1}) - q_inf(r_i) for the successive ratios in [1, 2]; u = hypot of their u",
                              steps=[{"to_ratio": s[0], "difference": s[1], "u": s[2]} for s in steps]))
        beyond = [x for x in region_a if x["ratio"] > 2.0 + 1e-9]
        if beyond and finite(q2):
            last = beyond[-1]
            d, u = last["q_inf"]["value"] - q2, math.hypot(last["q_inf"]["u"], u2)
            items.append(Item("region_a.falls_after_2", "beyond about 2 q_inf decreases (the heavy core sinks; q under-reads)", "< 0",
                              d, u, "", sign_verdict(d, u, False), f"q_inf(largest ratio) - q_inf(2) negative beyond {SIGNIFICANT:g} u",
                              "q_inf at the largest ratio minus q_inf at 2", to_ratio=last["ratio"]))
            m2, mu2 = val(2.0, "mixing_index_inf")
            mlast, mulast = last["mixing_index_inf"]["value"], last["mixing_index_inf"]["u"]
            items.append(Item("region_a.mixing_index_after_2", "the paper's q fails beyond 2: a measure independent of where the core sits",
                              None, mlast - m2, math.hypot(mulast, mu2), "", "reported",
                              "no verdict: the paper has no such measure; compare its sign with region_a.falls_after_2",
                              "mixing_index_inf at the largest ratio minus at 2 (the contact mixing index, docs/observables.md)",
                              to_ratio=last["ratio"]))

    # Region B near zero against the floor.
    for x in fig2:
        if x["ratio"] < 0.8:
            v, u = x["q_excess_inf"]["value"], x["q_excess_inf"]["u"]
            verdict = "no data" if not finite(v) else "agrees" if v <= NEAR_ZERO else (
                "differs" if v - SIGNIFICANT * (u if finite(u) else 0) > NEAR_ZERO else "inconclusive")
            items.append(Item(f"region_b.near_zero@{x['ratio']:g}", "region B (ratio < 0.8): a very low radial segregation, q_inf close to 0",
                              0.0, v, u, "", verdict, f"q_excess_inf <= {NEAR_ZERO:g}; differs when above it by more than {SIGNIFICANT:g} u",
                              "q_excess_inf: the plateau q above the measured noise floor",
                              ratio=x["ratio"], q_inf=x["q_inf"]["value"], q_floor_inf=x["q_floor_inf"]["value"],
                              q_inf_minus_floor=x["q_inf"]["value"] - x["q_floor_inf"]["value"]))

    # Is the window a plateau? The paper: q "usually shows a saturating behaviour in time to a
    # value q_inf". The change of q_excess across the window, per ratio.
    drifts = []
    for x in fig2:
        per = [(k, plateau_drift(study, k, "q_excess_mean")) for k in study.done_runs(x["ratio"])]
        per = [(k, d) for k, d in per if finite(d[0])]
        if not per:
            continue
        v, u = combine_estimates([d[0] for _, d in per], [d[1] for _, d in per])
        drifts.append({"ratio": x["ratio"], "change": v, "u": u, "per_run": [d[0] for _, d in per]})
        flat = abs(v) <= SIGNIFICANT * u if finite(u) else None
        items.append(Item(f"plateau.drift@{x['ratio']:g}", "q(t) saturates in time to q_inf (the q_inf window is a plateau)",
                          0.0, v, u, "", "no data" if flat is None else "agrees" if flat else "differs",
                          f"the change within {SIGNIFICANT:g} u of zero (differs: q_excess still drifts; q_inf is then "
                          "the window's mean, not a final value)",
                          "least-squares slope of q_excess_mean through the window's block means times the window's "
                          "length; mean over the replicas, u = max(combined fit se, replica spread / sqrt(n))",
                          q_excess_inf=x["q_excess_inf"]["value"], blocks=per[0][1][2], ratio=x["ratio"]))
    tables["plateau_drift"] = drifts

    # The end slices: what the caps add to region B's plateau (no verdict; the paper's q_inf is the
    # whole length's).
    split = []
    for x in fig2:
        per = [e for e in (end_slice_split(study, k) for k in study.done_runs(x["ratio"])) if e]
        if per:
            row = {"ratio": x["ratio"], "runs": len(per)}
            for name in ("interior", "low_cap", "high_cap"):
                row[name], row[name + "_u"] = combine_estimates([e[name][0] for e in per], [e[name][1] for e in per])
            split.append(row)
    tables["end_slices"] = split
    for row in split:
        if row["ratio"] < 0.8:
            items.append(Item(f"region_b.interior@{row['ratio']:g}", "region B: q_inf close to 0 (its whole-length average "
                              "without the two slices at the end caps)", 0.0, row["interior"], row["interior_u"], "",
                              "reported", f"no verdict (the paper's q_inf is the whole length's): beside region_b.near_zero, "
                              f"against {NEAR_ZERO:g}", "plateau mean of the mean q_excess over the slices between the two "
                              "end slices; u as fig2's (block standard error, combined over replicas)",
                              low_cap=row["low_cap"], high_cap=row["high_cap"], ratio=row["ratio"]))

    # The boundary between the regions.
    for n in ("q_excess_inf", "q_inf"):
        b = boundary(fig2, n)
        if b:
            lo_ok = b["value"] >= 0.8 - SIGNIFICANT * (b["u"] if finite(b["u"]) else 0)
            hi_ok = b["value"] <= 1.0 + SIGNIFICANT * (b["u"] if finite(b["u"]) else 0)
            items.append(Item(f"boundary.{n}", "the boundary between regions B (< 0.8) and A (>= 1) lies between 0.8 and 1", "0.8-1",
                              b["value"], b["u"], "", "agrees" if finite(b["value"]) and lo_ok and hi_ok else (
                                  "no data" if not finite(b["value"]) else "differs"),
                              f"the crossing within [0.8, 1] widened by {SIGNIFICANT:g} u",
                              f"first ratio (ascending) where {n}, interpolated linearly between ratios, reaches halfway between its "
                              "least and largest value; u from Monte Carlo over each ratio's u",
                              bracket=b["bracket"], level=b["level"], draws_with_crossing=b["share"]))

    # Least segregation.
    for n in ("q_excess_inf", "q_inf", "mixing_index_inf"):
        ok = [x for x in fig2 if finite(x[n]["value"])]
        if not ok:
            continue
        least = min(ok, key=lambda x: x[n]["value"])
        tied = [x["ratio"] for x in ok if x[n]["value"] - least[n]["value"] <=
                SIGNIFICANT * math.hypot(x[n]["u"] if finite(x[n]["u"]) else 0, least[n]["u"] if finite(least[n]["u"]) else 0)]
        is_half = lambda r: abs(r - 0.5) < 1e-9  # noqa: E731
        verdict = ("agrees" if is_half(least["ratio"]) and len(tied) == 1 else
                   "inconclusive" if any(is_half(r) for r in tied) else "differs")
        items.append(Item(f"least_segregation.{n}", "the least radial segregation at density ratio 0.5 (1:2)", 0.5,
                          least["ratio"], nan, "", verdict,
                          f"argmin of {n} is 0.5 and every other ratio lies beyond {SIGNIFICANT:g} combined u of it "
                          "(inconclusive: 0.5 is one of several within that)",
                          f"the ratio of the least {n}", indistinguishable=tied, least_value=least[n]["value"]))

    # Ratio 2: the rise.
    rise_runs = [run_rise(study, k, c) for c in ("q", "q_excess") for k in study.done_runs(rise_ratio)]
    rise_runs = [r for r in rise_runs if r]
    tables["rise"] = {"ratio": rise_ratio, "q": [r for r in rise_runs[:len(rise_runs) // 2]],
                      "q_excess": [r for r in rise_runs[len(rise_runs) // 2:]]}
    if rise_runs:
        qr = tables["rise"]["q"]
        for name, statement, target in (
                ("t90_max", "at ratio 2 q saturates after about 30 s everywhere (a radial core everywhere after about 30 s)", 30.0),
                ("t90_drum_mean", "at ratio 2 q saturates after about 30 s", 30.0)):
            v, u = combine_times([r[name] for r in qr], interval)
            items.append(Item(f"rise.{name}", statement, target, v, u, "s", about(v, target, u),
                              f"about: within {ABOUT:.0%} of {target:g} s widened by {SIGNIFICANT:g} u",
                              "t90_max: the latest over the slices of the first time q(t, z_k) reaches 90 % of its plateau mean "
                              "(interpolated between samples); t90_drum_mean: the same for the slice-averaged q_mean against q_inf; "
                              "mean over replicas, u = sqrt(replica se^2 + interval^2 / 12)", ratio=rise_ratio))
        v, u = combine_times([r["t90_mean"] for r in qr], interval)
        items.append(Item("rise.t90_mean", "q rises steeply everywhere", None, v, u, "s", "reported",
                          "no verdict (the paper gives no number)", "mean over the slices of t90", ratio=rise_ratio))
        v, u = combine_times([r["rise_duration_mean"] for r in qr], interval)
        items.append(Item("rise.duration_mean", "the slope of q(t, z) starts very steeply in t everywhere", None, v, u, "s", "reported",
                          "no verdict (the paper gives no number)", "mean over the slices of t90 - t10", ratio=rise_ratio))
        slope, u = combine_estimates([r["t50_per_distance"] for r in qr], [r["t50_per_distance_se"] for r in qr])
        items.append(Item("rise.later_further", "the increase in q starts the later the further a region is from z = 0", "> 0",
                          slope, u, "s/m", sign_verdict(slope, u, True), f"slope positive beyond {SIGNIFICANT:g} u",
                          "least-squares slope of t50 (time to half the plateau) of the slices against |z|, both halves; "
                          "mean over replicas, u = max(combined fit se, replica spread / sqrt(n))",
                          rank_correlation=mean([r["t50_rank_correlation"] for r in qr]),
                          small_half=mean([r["t50_per_distance_small_half"] for r in qr]),
                          large_half=mean([r["t50_per_distance_large_half"] for r in qr]), ratio=rise_ratio))

    # Ratio 0.5: the wave.
    waves = [w for w in (run_wave(study, k, interval) for k, _ in runs_at(study.db, wave_ratio)) if w]
    tables["wave"] = {"ratio": wave_ratio, "runs": waves}
    if waves:
        sm = [w["small"] for w in waves]
        at_if = [s["start_at_interface"] for s in sm]
        v, u = combine_times([s["start_time"] for s in sm], interval)
        items.append(Item("wave.start", "at ratio 0.5 the wave starts from the initial interface, z = 0", 0.0,
                          mean([s["start_z"] for s in sm]), nan, "m",
                          "agrees" if at_if and all(at_if) else ("no data" if any(a is None for a in at_if) else "differs"),
                          "in every run the first significant slices of the small half include the interface slice",
                          "the centre of the significant small-half slice nearest z = 0 at the first sample with any; "
                          "significant: q > q_floor + margin q_floor_sd and q_excess >= min_excess (the front's rule)",
                          start_time=v, start_time_u=u, at_interface=at_if, ratio=wave_ratio))
        v, u = combine_estimates([s["edge_speed"] for s in sm], [s["edge_speed_se"] for s in sm])
        items.append(Item("wave.direction", "the wave moves to the left, into the region initially occupied by small particles", "< 0",
                          v, u, "m/s", sign_verdict(v, u, False), f"speed negative beyond {SIGNIFICANT:g} u",
                          "least-squares slope of the wave's leading edge against t from its start to its arrival at the cap "
                          "(the wave: the contiguous run of significant slices around the half's largest q_excess)",
                          peak_speed=mean([s["peak_speed"] for s in sm]), ratio=wave_ratio))
        v, u = combine_times([s["arrival_time"] for s in sm], interval)
        stalled = [s for s in sm if finite(s["start_time"]) and not finite(s["arrival_time"])]
        items.append(Item("wave.arrival", "the wave reaches the cylinder end cap at about t = 40 s", 40.0, v, u, "s",
                          "differs" if stalled else about(v, 40.0, u),
                          f"about: within {ABOUT:.0%} of 40 s widened by {SIGNIFICANT:g} u, in every run (a run whose wave "
                          "ends before the cap differs)",
                          "first sample at which the wave of the wave's track (from its start, not vanished for more than "
                          f"{WAVE_GAP:g} s) includes the end slice at the low cap; the crossing lies within one sample "
                          "interval before it; mean over the runs that arrive", per_run=[s["arrival_time"] for s in sm],
                          track_end=[s["track_end_time"] for s in sm], reach=[s["reach"] for s in sm],
                          end_slice_wave=[s["end_slice_wave"] for s in sm],
                          end_slice_first_significant=[s["end_slice_first_significant"] for s in sm],
                          recorded_front_arrival=[s["recorded_arrival_time"] for s in sm], ratio=wave_ratio))
        reach = [s["reach"] for s in sm]
        items.append(Item("wave.reach", "the wave travels from z = 0 to the cylinder end cap", mean([s["cap_z"] for s in sm]),
                          mean(reach), sd(reach) / math.sqrt(len([r for r in reach if finite(r)]))
                          if len([r for r in reach if finite(r)]) > 1 else nan, "m", "reported",
                          "no verdict of its own (wave.arrival's): how far the wave got; the paper's value is the cap",
                          "the outermost leading edge of the wave's track (to its arrival, else to its end), mean over the runs; "
                          "u: the replica spread / sqrt(n)", per_run=reach, track_end=[s["track_end_time"] for s in sm],
                          ratio=wave_ratio))
        v, u = combine_times([s["dissolved_time"] for s in sm], interval)
        final = [s["amplitude_final"] / s["amplitude_max"] if finite(s["amplitude_max"]) and s["amplitude_max"] > 0 else nan for s in sm]
        qe05, _ = val(wave_ratio, "q_excess_inf")
        ok = all(finite(s["dissolved_time"]) for s in sm) and finite(qe05) and qe05 <= NEAR_ZERO
        no_wave = any(not finite(s["start_time"]) for s in sm)
        items.append(Item("wave.dissolves", "after reaching the cap the wave dissolves completely, q_inf about 0 everywhere", None,
                          v, u, "s", "no data" if no_wave else "agrees" if ok else "differs",
                          f"in every run no small-half slice is significant from some sample after the arrival to the end, and q_excess_inf <= {NEAR_ZERO:g}",
                          "the first sample after the arrival from which on no slice of the small half is significant",
                          amplitude_final_over_max=final, q_excess_inf=qe05, ratio=wave_ratio))
        lg = [w["large"] for w in waves]
        rel = [l["amplitude_max"] / s["amplitude_max"] if finite(s["amplitude_max"]) and s["amplitude_max"] > 0 else nan
               for l, s in zip(lg, sm)]
        worst = max((r for r in rel if finite(r)), default=nan)
        items.append(Item("wave.right_half", "no pronounced wave in the right half (originally large particles)", f"< {PRONOUNCED:g}",
                          worst, nan, "", "no data" if not finite(worst) else ("agrees" if worst < PRONOUNCED else "differs"),
                          f"the large half's largest slice-mean q_excess below {PRONOUNCED:g} of the small half's, in every run",
                          "max over t of the mean q_excess over the large half's slices, over the same of the small half",
                          significant_share=[l["significant_share"] for l in lg],
                          arrival_high_cap=[l["arrival_time"] for l in lg], ratio=wave_ratio))

    # The settled beds: equal for every ratio?
    beds = settled_beds(study)
    tables["settled_bed"] = beds
    if beds:
        h = [b["bed_height_mm"] for b in beds]
        w = [b["interface_width_mm"] for b in beds if finite(b["interface_width_mm"])]
        items.append(Item("settled_bed.height", "every ratio starts from an equally settled bed (the issue; the paper says "
                          "nothing of its preparation)", None, mean(h), max(h) - min(h), "mm", "reported",
                          "the spread (max - min over the runs) is the uncertainty",
                          "bed_height of the t = 0 sample (the free surface's height above the axis at the centre), "
                          "mean over the done runs", min=min(h), max=max(h), runs=len(h)))
        items.append(Item("settled_bed.interface_width", "a sharp interface at z = 0 (the paper's initial condition)", None,
                          mean(w) if w else nan, (max(w) - min(w)) if w else nan, "mm", "reported",
                          "the spread (max - min over the runs) is the uncertainty",
                          "interface_width of the t = 0 sample (c_large from 0.1 to 0.9 along z), mean over the done runs",
                          min=min(w) if w else nan, max=max(w) if w else nan))
        speeds = [b["speed_from_energy"] for b in beds]
        items.append(Item("settled_bed.residual_speed", "settled: the motion left at t = 0, the same scale at every ratio",
                          None, max(speeds), max(speeds) - min(speeds), "m/s", "reported",
                          "the spread (max - min over the runs) is the uncertainty; the settle criterion itself "
                          "(the unweighted rms translational speed below the threshold) is the engine's, checked "
                          "every 200 steps while settling",
                          "the largest over the runs of sqrt(2 E / m_mean), E the kinetic energy per particle at "
                          "t = 0 (rotation included) and m_mean the mean particle mass: a mass-weighted speed "
                          "scale, not the criterion read back",
                          threshold=[b["settle_threshold"] for b in beds][0], min=min(speeds)))

    # The angle of repose.
    angles = []
    for r in study.ratios:
        per = [angle_plateau(study, k) for k in study.done_runs(r)]
        per = [p for p in per if finite(p[0])]
        if per:
            v, u = combine_estimates([p[0] for p in per], [p[2] for p in per])
            angles.append({"ratio": r, "mean": v, "u": u, "sd_in_time": mean([p[1] for p in per]), "runs": len(per)})
    tables["angle_of_repose"] = angles
    if angle_reference is not None:
        ref, ref_u = angle_reference["lammps"]["mean_deg"], angle_reference["lammps"]["se_deg"]
        ref_text = (f"the paper's model run in LAMMPS from the reference bed (ratio 0.5), its frames read by "
                    f"segwave's free-surface fit: {ref:.2f} ± {ref_u:.2f} degree (angle_side_by_side.json)")
    else:
        ref, ref_u = LAMMPS_ANGLE, 0.0
        ref_text = f"the paper's model run in LAMMPS ({LAMMPS_ANGLE:g} degree, design/PHYSICS.md)"
    if angles:
        means = [a["mean"] for a in angles]
        overall = mean(means)
        u = max(sd(means) / math.sqrt(len(means)) if len(means) > 1 else 0.0,
                math.sqrt(sum(a["u"] ** 2 for a in angles if finite(a["u"]))) / len(angles))
        items.append(Item("angle_of_repose.mean", "the dynamic angle of repose agrees with experiment (the model was tuned so; no value in the paper)",
                          ref, overall, u, "degree",
                          "agrees" if abs(overall - ref) <= ANGLE_TOLERANCE + SIGNIFICANT * math.hypot(u, ref_u) else "differs",
                          f"within {ANGLE_TOLERANCE:g} degree (+{SIGNIFICANT:g} combined u) of {ref_text}",
                          "mean over the ratios of the plateau-window mean angle of repose of each ratio",
                          spread_over_ratios=sd(means), min=min(means), max=max(means),
                          sd_in_time=mean([a["sd_in_time"] for a in angles])))
    if angle_reference is not None:
        a = angle_reference
        d, du = a["segwave"]["mean_deg"] - a["lammps"]["mean_deg"], math.hypot(a["segwave"]["se_deg"], a["lammps"]["se_deg"])
        items.append(Item("angle_of_repose.same_bed", "the paper's model: segwave against LAMMPS on the same scene (not in the paper)",
                          0.0, d, du, "degree",
                          "agrees" if abs(d) <= SIGNIFICANT * du else "differs",
                          f"the difference within {SIGNIFICANT:g} combined standard errors of zero",
                          "segwave's mean angle minus LAMMPS's over the frames from "
                          f"{a.get('from_s', nan):g} to {a.get('to_s', nan):g} s, both from the reference deck's settled bed "
                          "(scripts/angle_side_by_side); standard errors of the frame means (frames "
                          f"{a.get('every_s', nan):g} s apart)",
                          segwave=a["segwave"]["mean_deg"], lammps=a["lammps"]["mean_deg"],
                          frames=[a["segwave"]["frames"], a["lammps"]["frames"]]))

    # Fig. 4.
    fig4 = fig4_measures(study, study_bin, wave_ratio, fig4_times)
    tables["fig4"] = fig4
    if fig4:
        add_fig4_items(items, fig4)
    return items, tables, interval


def boundary(fig2, name):
    import numpy as np
    rows = [x for x in fig2 if finite(x[name]["value"])]
    if len(rows) < 2:
        return None
    r = np.array([x["ratio"] for x in rows])
    v = np.array([x[name]["value"] for x in rows])
    u = np.array([x[name]["u"] if finite(x[name]["u"]) else 0.0 for x in rows])

    def crossing(vals):
        level = (vals.min() + vals.max()) / 2
        for i in range(1, len(vals)):
            if vals[i - 1] < level <= vals[i]:
                return r[i - 1] + (level - vals[i - 1]) / (vals[i] - vals[i - 1]) * (r[i] - r[i - 1]), (r[i - 1], r[i]), level
        return nan, None, level

    value, bracket, level = crossing(v)
    rng = np.random.default_rng(20240501)
    draws = [crossing(v + u * rng.standard_normal(len(v)))[0] for _ in range(BOUNDARY_DRAWS)]
    ok = [d for d in draws if finite(d)]
    return {"value": value, "u": sd(ok) if len(ok) > 1 else nan, "bracket": bracket, "level": level,
            "share": len(ok) / BOUNDARY_DRAWS}


def fig4_measures(study, study_bin, ratio, times):
    runs = fig4_snapshots(study, ratio, times)
    if not runs:
        return None
    out = {"ratio": ratio, "runs": []}
    for key, chosen in runs.items():
        seed = int(run_params(study.db, key).get("scene.seed", "1"))
        sections = [snapshot_sections(study_bin, f, seed, study.root) for _, _, f, _ in chosen]
        first = sections[0]
        panels = cross_section_panels(first["drum_length"], first["slice_width"])
        out["runs"].append({"run_key": key, "replica": study.replica(key), "panels": panels,
                            "rows": [{"row": row, "requested_time": T, "snapshot_time": ts,
                                      "file": os.path.relpath(f, study.root)} for row, T, f, ts in chosen],
                            "summary": [summarize_section(s, panels) for s in sections],
                            "sections": sections})
    return out


def add_fig4_items(items, fig4):
    run = fig4["runs"][0]
    # Rows by their place: the paper's 1.3, 10.3 and 30.5 s (or the times asked for instead).
    by_row = {r["row"]: s for r, s in zip(run["rows"], run["summary"])}
    extra = {"run_key": run["run_key"], "ratio": fig4["ratio"]}
    crit_core = (f"a core: the large-volume share inside R/2 (below the top layer) exceeds that outside it by more "
                 f"than {CORE_MARGIN:g} spreads of its shuffled null, with at least {CORE_MIN_SHARE:.0%} large volume there")
    s13 = by_row.get(0)
    if s13:
        p = s13["panels"]
        ok = p[2]["core"] and not p[0]["core"] and (p[1]["c_core"] or 0) <= (p[2]["c_core"] or 0)
        items.append(Item("fig4.core_near_interface_1.3", "t = 1.3 s: a core of large particles near the interface (c), smaller further away (b), none far away (a)",
                          "c: core, b: smaller, a: none", [x["core"] for x in p], nan, "", "agrees" if ok else "differs",
                          crit_core + "; (c) has one, (a) none, (b)'s core share at most (c)'s",
                          "the three cross-sections are the slices holding z = -3/4, -1/2, -1/4 of L/2",
                          c_core=[x["c_core"] for x in p], z=[x["z"] for x in p], snapshot_time=s13["time"], **extra))
        items.append(Item("fig4.core_extent_1.3", "t = 1.3 s: the core reaches from the interface part way into the left half", None,
                          s13["core_far"], nan, "m", "reported", "no verdict (the paper gives no length)",
                          "the outer edge (towards the low cap) of the outermost small-half slice with a core",
                          core_near=s13["core_near"], **extra))
        share = s13["top_share_reached"]
        core = s13["core_share_reached"]
        verdict = "no data" if not (finite(share) and finite(core)) else ("agrees" if share <= SURFACE_SHARE * core else "differs")
        items.append(Item("fig4.no_large_at_surface_1.3", "no large particles close to the free surface (a core flow, not a surface flow)", 0.0,
                          share, nan, "", verdict, f"the top layer's large share at most {SURFACE_SHARE:g} of the core's",
                          "mean over the small-half slices large spheres have reached (> 5 % large volume) of the large-volume share "
                          "of the top layer (centres within one large diameter below the fitted free surface)",
                          core_share=core, slice_share=s13["slice_share_reached"], large_in_top=s13["large_in_top_reached"],
                          large_in_core=s13["large_in_core_reached"], **extra))
    s103 = by_row.get(1)
    if s103:
        far13 = s13["core_far"] if s13 else nan
        far = s103["core_far"]
        width = run["sections"][0]["slice_width"]
        extends = finite(far) and (not finite(far13) or far < far13 - width / 2)
        items.append(Item("fig4.core_extends_10.3", "t = 10.3 s: the core extends far into the left half (d)", "further than at 1.3 s",
                          far, nan, "m", "agrees" if extends and s103["panels"][0]["core"] else "differs",
                          "its outer edge lies further from z = 0 than at 1.3 s and the far cross-section (d) has a core",
                          "as fig4.core_extent_1.3, at 10.3 s", core_at_1_3=far13, **extra))
        p = s103["panels"]
        gone = (not p[1]["core"]) and (not p[2]["core"]) if s13 and s13["panels"][2]["core"] else None
        items.append(Item("fig4.dissolves_where_it_was_10.3", "t = 10.3 s: the core starts to dissolve where it was (e), (f)", "e, f: no core",
                          [x["core"] for x in p], nan, "", "no data" if gone is None else ("agrees" if gone else "differs"),
                          "(e) and (f) have no core where (c) had one at 1.3 s", crit_core, core_near=s103["core_near"],
                          c_core=[x["c_core"] for x in p], **extra))
    # The interface slice (the small-half slice touching z = 0), left out of the columns: in the
    # study's beds (settled behind a divider) it holds no large centre at t = 0, so a core there
    # is migration too. Reported beside the columns' verdicts, as a sensitivity.
    rows = [by_row.get(i) for i in range(3)]
    sections = {id(s): sec for s, sec in zip(run["summary"], run["sections"])}
    at_interface = []
    for s_ in rows:
        sl = max(sections[id(s_)]["small_half"], key=lambda r: r["lo"]) if s_ else None
        at_interface.append(None if sl is None else {"time": s_["time"], "z": sl["z"], "core": sl["core"],
                                                     "c_core": sl["c_core"], "core_contrast_z": sl["core_contrast_z"],
                                                     "n_large": sl["n_large"]})
    if any(x is not None for x in at_interface):
        items.append(Item("fig4.interface_slice_core", "a core near the initial interface (the slice next to z = 0, not one of the columns)",
                          None, [x["core"] if x else None for x in at_interface], nan, "", "reported",
                          "no verdict: a sensitivity of the columns' choice (docs/results-method.md, Fig. 4)", crit_core,
                          rows=at_interface, **extra))
    s305 = by_row.get(2)
    if s305:
        items.append(Item("fig4.no_core_30.5", "t = 30.5 s: the whole core has dissolved, a well-mixed state throughout (g)-(i)", 0,
                          s305["core_slices"], nan, "slices", "agrees" if s305["core_slices"] == 0 else "differs",
                          "no small-half slice has a core", crit_core,
                          panels_core=[x["core"] for x in s305["panels"]], **extra))


# ---- output --------------------------------------------------------------------------------------

CSV_COLUMNS = ("id", "value", "uncertainty", "unit", "paper_value", "verdict", "paper_statement", "criterion", "definition")


def write_outputs(out_dir, study, items, tables, interval, wave_ratio, rise_ratio):
    out_dir = pathlib.Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    doc = {"what": "segwave against Dury & Ristow (1999), point by point; definitions in docs/results-method.md",
           "database": study.file.name, "sample_interval": interval, "wave_ratio": wave_ratio, "rise_ratio": rise_ratio,
           "criteria": {"near_zero": NEAR_ZERO, "about": ABOUT, "significant": SIGNIFICANT, "pronounced": PRONOUNCED, "wave_gap": WAVE_GAP,
                        "surface_share": SURFACE_SHARE, "core_margin": CORE_MARGIN, "core_min_share": CORE_MIN_SHARE,
                        "core_shuffles": CORE_SHUFFLES, "angle_reference_without_side_by_side": LAMMPS_ANGLE,
                        "angle_tolerance": ANGLE_TOLERANCE},
           "items": [i.d for i in items], "tables": without_tracks(tables)}
    write_atomic(out_dir / "comparison.json", json.dumps(clean(doc), indent=1, sort_keys=False) + "\n")
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_COLUMNS)
    for i in items:
        row = clean(i.d)
        w.writerow(["" if row.get(c) is None else (json.dumps(row[c]) if isinstance(row[c], (list, dict, bool)) else row[c])
                    for c in CSV_COLUMNS])
    write_atomic(out_dir / "comparison.csv", buf.getvalue())
    write_atomic(out_dir / "comparison.md", markdown(items))
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(("replica", "run_key", "half", "t", "edge", "peak_z", "amplitude"))
    for run in tables.get("wave", {}).get("runs", []):
        for half in ("small", "large"):
            for row in run[half]["track"]:
                w.writerow([run["replica"], run["run_key"], half] + ["" if not finite(v) else v for v in row])
    write_atomic(out_dir / "wave_track.csv", buf.getvalue())
    if tables.get("fig4"):
        buf = io.StringIO()
        cols = ("t", "slice", "z", "lo", "hi", "n_small", "n_large", "n_large_core", "n_large_top", "c_slice", "c_core",
                "c_outer", "c_top", "core_contrast", "core_contrast_z", "core", "q", "q_floor", "q_excess", "c_large")
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(("replica",) + cols)
        for run in tables["fig4"]["runs"]:
            for sec in run["sections"]:
                for r in sec["small_half"]:
                    r = clean(r)
                    w.writerow([run["replica"]] + ["" if r[c] is None else r[c] for c in cols])
        write_atomic(out_dir / "fig4_sections.csv", buf.getvalue())


def shown(v, u=None, unit=""):
    """A value for the eye: 4 significant digits, '± u' (2 digits), lists and booleans as JSON."""
    v = clean(v)
    if isinstance(v, (list, dict, bool)) or v is None:
        text = json.dumps(v)
    elif isinstance(v, float):
        text = f"{v:.4g}"
    else:
        text = str(v)
    if finite(u):
        text += f" ± {u:.2g}"
    return text + (f" {unit}" if unit and v is not None else "")


def markdown(items):
    """comparison.md: the items as a table, for docs/results.md (the 'why' is the author's)."""
    lines = ["| id | the paper | paper's value | segwave | verdict | criterion |", "|---|---|---|---|---|---|"]
    for i in items:
        d = i.d
        cells = [f"`{d['id']}`", d["paper_statement"], shown(d["paper_value"]), shown(d["value"], d["uncertainty"], d["unit"]),
                 d["verdict"], d["criterion"]]
        lines.append("| " + " | ".join(str(c).replace("|", "/") for c in cells) + " |")
    return "\n".join(lines) + "\n"


def without_tracks(tables):
    """The tables for the JSON: the wave's per-sample track goes to wave_track.csv and Fig. 4's
    cross-sections to fig4_sections.csv instead."""
    out = dict(tables)
    if out.get("fig4"):
        out["fig4"] = {**out["fig4"], "runs": [{k: v for k, v in r.items() if k != "sections"} for r in out["fig4"]["runs"]]}
    if "wave" in out:
        out["wave"] = {**out["wave"], "runs": [{**r, **{h: {k: v for k, v in r[h].items() if k != "track"}
                                                           for h in ("small", "large")}} for r in out["wave"]["runs"]]}
    return out


def write_atomic(path, text):
    tmp = pathlib.Path(f"{path}.tmp-{os.getpid()}")
    tmp.write_text(text)
    os.replace(tmp, path)


def default_study_binary():
    here = pathlib.Path(__file__).resolve().parent
    built = here.parent / "build" / "study" / "study"
    return str(built) if built.is_file() else "study"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("results", help="results.sqlite, or a directory holding it (and runs/<key>/snapshots for Fig. 4)")
    ap.add_argument("--out", default=".", help="directory for comparison.json, comparison.csv, fig4_sections.csv")
    ap.add_argument("--study", default=default_study_binary(), help="the study binary (for `study observe`)")
    ap.add_argument("--wave-ratio", type=float, default=0.5, help="ratio of Fig. 3(b) and Fig. 4 (default 0.5)")
    ap.add_argument("--rise-ratio", type=float, default=2.0, help="ratio of Fig. 3(a) (default 2)")
    ap.add_argument("--fig4-times", type=float, nargs=3, default=PAPER_TIMES, metavar="T",
                    help="the three times of Fig. 4's rows [s] (default 1.3 10.3 30.5, the paper's)")
    ap.add_argument("--angle-reference", metavar="JSON",
                    help="scripts/angle_side_by_side's summary.json: the angle against LAMMPS from the same bed "
                         f"(default: against {LAMMPS_ANGLE:g} degree)")
    args = ap.parse_args(argv)
    study = Study(args.results)
    ref = read_angle_reference(args.angle_reference) if args.angle_reference else None
    items, tables, interval = compare(study, args.study, args.wave_ratio, args.rise_ratio, args.fig4_times, ref)
    write_outputs(args.out, study, items, tables, interval, args.wave_ratio, args.rise_ratio)
    for i in items:
        d = i.d
        v = d["value"]
        shown = f"{v:.4g}" if finite(v) else json.dumps(clean(v))
        u = f" ± {d['uncertainty']:.2g}" if finite(d["uncertainty"]) else ""
        print(f"{d['id']:<40} {shown}{u} {d['unit']}  [{d['verdict']}]")
    return 0


if __name__ == "__main__":
    main()
