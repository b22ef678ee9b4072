#!/usr/bin/python3
"""Speed against accuracy (issue 11, docs/speed-accuracy.md): every setting of a set of study
databases against a reference setting, metric by metric, in units of the combined standard error
of the replicas, with each setting's cost.

A *setting* is a run's fully defaulted parameters without the seed and the small density (the
replicas and density ratios of one grid point); its label is where it differs from the reference
("numerics.steps_per_contact=10"). A *metric* is one number per run, taken from whatever columns
the database has (so observables added later are picked up without a change here):
  - every REAL column of `samples` (per sample: kinetic energy, angle of repose, q_mean, front,
    q_excess, mixing index, flowing-layer thickness, surface speed, ...), as its mean over the
    first and the second half of the run ("name@early", "name@late"; NULL samples skipped);
  - every REAL column of `profile` (per slice: q, q_excess, ...), as its mean over the second
    half in the left (z < 0) and right (z > 0) half of the drum ("name[z<0]@late", ...);
  - every REAL column of `summary` except bookkeeping and standard errors (q_inf, the front's
    arrival time, penetration, ...).
Diagnostics of the numerics (max_overlap, contacts per particle) are left out unless --all.
Per setting, density ratio and metric: the mean over the replicas and its standard error s/sqrt(n);
against the reference's, z = (mean - mean_ref) / sqrt(se^2 + se_ref^2) (z of a metric whose
spread is zero on both sides: 0 when the means are equal, else infinite). With 3 replicas a side
z is Student's t with about 4 Welch-Satterthwaite degrees of freedom, not a normal variable: noise
alone puts 12 % of metrics beyond |z| = 2, not 4.6 %; z_normal is the normal z of the same tail
probability. A setting is *inside noise* when both
  - no headline metric (HEADLINE: q_inf, q_excess_inf, mixing_index_inf, q_mean@early and the
    late angle of repose, surface speed, flowing-layer thickness and kinetic energy, at every
    ratio) differs at a family-wise 5 %: every |z_normal| <= the Bonferroni bound
    Phi^-1(1 - 0.05 / (2 m)) over the m headline metrics compared (2.96 for 16), and
  - no more metrics of all lie beyond |z| = 2 than noise alone gives: the count is at most its
    expectation under noise (the sum of each metric's tail probability at its own degrees of
    freedom) plus two standard deviations (metrics taken as independent; correlated ones widen
    the true spread, so this errs towards calling a setting outside).
The issue's literal rule, every |z| <= 2, is reported as every_within_2: with 124 metrics it
fails an identical setting almost always (and with 16 about half the time), so it cannot tell
settings apart; docs/speed-accuracy.md, "The verdict". Cost (--cost steps, the default): the setting's steps (total_steps,
summed over the ratios, mean over the replicas; the chart's settings share one scene, so steps
are particle-steps up to a constant) times the per-step cost factors given with --step-cost
KEY=VALUE=FACTOR (measured side by side with `study bench --variant`, e.g.
numerics.integrator=predictor_verlet=1.05), relative to the reference's. With --cost wall: the
mean over the replicas of the summed wall seconds of a setting's runs (recorded from their
checkpoints), where every run has them. Steps are the default because wall seconds on a shared
host measure its load as much as the setting (runs of one chart measured 7e6 to 2.3e7
particle-steps/s per core on the same 2-core host, docs/speed-accuracy.md). Binary-collision metrics (head-on, the setting's integrator, N and
restitution; analytic, no database): the worst-case-over-phase relative errors of e and t_c, and
the error of e averaged over the phases (what a bed of many collisions realises: velocity
Verlet's error changes sign with the phase and mostly cancels, predictor Verlet's does not).

usage: speed_accuracy.py --reference REF.sqlite [--reference-setting KEY=VALUE ...] DB.sqlite [DB.sqlite ...]
                         [--cost steps|wall] [--step-cost KEY=VALUE=FACTOR ...]
                         [--format table|csv|json] [--long] [--all] [--exclude NAME ...]
"""
import argparse
import csv
import io
import json
import math
import sys
from statistics import NormalDist

from segwave_results import fail, open_results, parse_params

DIAGNOSTICS = {"max_overlap", "contacts_per_particle", "wall_contacts_per_particle"}
NOT_METRICS = {"run_key", "idx", "step", "time", "sample_idx", "slice_idx", "z"}
SUMMARY_BOOKKEEPING = {"window_start", "window_end", "window_samples", "samples", "last_time"}
SETTING_FREE = ("scene.seed", "scene.small.density")  # what differs between replicas and ratios
INSIDE_NOISE = 2.0
NORMAL_TAIL = 0.0455002638963584  # P(|z| > 2), normal
FAMILY_ALPHA = 0.05  # the headline verdict's family-wise false-alarm rate
# The observables a setting must keep (issue 11's list, the plateau and late-half values): the
# verdict's headline family, per density ratio.
HEADLINE = ("q_inf", "q_excess_inf", "mixing_index_inf", "q_mean@early", "angle_of_repose@late",
            "surface_speed@late", "flowing_layer_thickness@late", "kinetic_energy@late")


def real_columns(db, table):
    cols = []
    for _, name, decl, *_ in db.execute(f"PRAGMA table_info({table})"):
        if name not in NOT_METRICS and "REAL" in (decl or "").upper():
            cols.append(name)
    return cols


def has_table(db, table):
    return db.execute("SELECT 1 FROM sqlite_master WHERE type = 'table' AND name = ?", (table,)).fetchone() is not None


def mean(xs):
    xs = [x for x in xs if x is not None and not math.isnan(x)]
    return sum(xs) / len(xs) if xs else float("nan")


def run_metrics(db, key, include_all):
    """{metric: value} of one run."""
    out = {}
    cols = [c for c in real_columns(db, "samples") if include_all or c not in DIAGNOSTICS]
    if cols:
        rows = db.execute(f"SELECT time, {', '.join(cols)} FROM samples WHERE run_key = ? ORDER BY idx", (key,)).fetchall()
        if rows:
            end = rows[-1][0]
            for j, c in enumerate(cols, start=1):
                out[c + "@early"] = mean([r[j] for r in rows if 0 < r[0] <= 0.5 * end])
                out[c + "@late"] = mean([r[j] for r in rows if r[0] > 0.5 * end])
    if has_table(db, "profile"):
        pcols = [c for c in real_columns(db, "profile") if include_all or c not in DIAGNOSTICS]
        if pcols:
            rows = db.execute(f"SELECT s.time, p.z, {', '.join('p.' + c for c in pcols)} FROM profile p JOIN samples s "
                              "ON s.run_key = p.run_key AND s.idx = p.sample_idx WHERE p.run_key = ?", (key,)).fetchall()
            if rows:
                end = max(r[0] for r in rows)
                for j, c in enumerate(pcols, start=2):
                    out[c + "[z<0]@late"] = mean([r[j] for r in rows if r[0] > 0.5 * end and r[1] < 0])
                    out[c + "[z>0]@late"] = mean([r[j] for r in rows if r[0] > 0.5 * end and r[1] > 0])
    if has_table(db, "summary"):
        scols = [c for c in real_columns(db, "summary")
                 if c not in SUMMARY_BOOKKEEPING and not c.endswith("_stderr")]
        if scols:
            row = db.execute(f"SELECT {', '.join(scols)} FROM summary WHERE run_key = ?", (key,)).fetchone()
            if row:
                for c, v in zip(scols, row):
                    out[c] = float("nan") if v is None else v
    return out


def load_runs(path, include_all):
    db = open_results(path)
    runs = []
    for key, ratio, replica, params_text, steps, wall in db.execute(
            "SELECT key, density_ratio, replica, params_text, total_steps, wall_seconds FROM runs "
            "WHERE status = 'done' ORDER BY density_ratio, replica, key"):
        params = parse_params(params_text)
        setting = {k: v for k, v in params.items() if k not in SETTING_FREE}
        runs.append({"key": key, "ratio": ratio, "replica": replica, "params": params, "setting": setting,
                     "steps": steps or 0, "wall": wall, "metrics": run_metrics(db, key, include_all), "db": path})
    return runs


def replica_of(run):
    """What tells a setting's replicas apart: the placement seed (two studies of one setting may
    both number their replicas from 0)."""
    return run["params"].get("scene.seed", str(run["replica"]))


def setting_id(setting):
    return tuple(sorted(setting.items()))


def short_value(v):
    """A canonical-text value as a reader writes it: 17-digit numbers to 6 significant digits."""
    try:
        return format(float(v), ".6g")
    except ValueError:
        return v


def short(label, width=28):
    """A setting's label as charts and tables print it: VV / PV, N, k."""
    text = (label.replace("numerics.", "").replace("contact.", "").replace("steps_per_contact", "N")
            .replace("integrator=velocity_verlet", "VV").replace("integrator=predictor_verlet", "PV")
            .replace("stiffness_scale", "k"))
    return text if len(text) <= width else text[: width - 1] + "…"


def label_of(setting, reference):
    """Where the setting differs from the reference, and always its integrator (the reference
    may use another one than the settings it grades)."""
    diff = [f"{k}={short_value(v)}" for k, v in sorted(setting.items())
            if reference.get(k) != v or (k == "numerics.integrator" and setting != reference)]
    return ", ".join(diff) if diff else "reference"


def stats(values):
    xs = [x for x in values if x is not None and not math.isnan(x)]
    n = len(xs)
    if n == 0:
        return float("nan"), float("nan"), 0
    m = sum(xs) / n
    se = math.sqrt(sum((x - m) ** 2 for x in xs) / (n - 1)) / math.sqrt(n) if n >= 2 else float("nan")
    return m, se, n


def incomplete_beta(x, a, b):
    """The regularized incomplete beta function I_x(a, b), by its continued fraction (modified
    Lentz), on the side of x where it converges fast."""
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    if x > (a + 1.0) / (a + b + 2.0):
        return 1.0 - incomplete_beta(1.0 - x, b, a)
    log_front = math.lgamma(a + b) - math.lgamma(a) - math.lgamma(b) + a * math.log(x) + b * math.log1p(-x)
    tiny = 1e-300
    c, d = 1.0, 1.0 - (a + b) * x / (a + 1.0)
    d = 1.0 / (d if abs(d) > tiny else tiny)
    f = d
    for m in range(1, 500):
        for num in (m * (b - m) * x / ((a + 2 * m - 1) * (a + 2 * m)),
                    -(a + m) * (a + b + m) * x / ((a + 2 * m) * (a + 2 * m + 1))):
            d = 1.0 + num * d
            d = 1.0 / (d if abs(d) > tiny else tiny)
            c = 1.0 + num / c
            c = c if abs(c) > tiny else tiny
            f *= c * d
        if abs(c * d - 1.0) < 1e-15:
            break
    return math.exp(log_front) * f / a


def t_tail(t, dof):
    """P(|T| > |t|) for Student's t with `dof` (not necessarily whole) degrees of freedom."""
    if math.isinf(t):
        return 0.0
    return incomplete_beta(dof / (dof + t * t), 0.5 * dof, 0.5)


def welch_dof(se, n, se_ref, n_ref):
    """Welch-Satterthwaite degrees of freedom of the difference of two means (nan if a side has
    no spread estimate)."""
    if n < 2 or n_ref < 2 or math.isnan(se) or math.isnan(se_ref):
        return float("nan")
    num = (se * se + se_ref * se_ref) ** 2
    den = se ** 4 / (n - 1) + se_ref ** 4 / (n_ref - 1)
    return num / den if den > 0 else float("nan")


def normal_equivalent(z, dof):
    """The normal-distribution z of the same two-sided tail probability as Student's t = z with
    `dof`: what |z| <= 2 means with 3 replicas a side (dof about 4), where t itself has heavy
    tails (P(|t| > 2) = 0.12 at dof 4, against 0.046 for a normal z)."""
    if math.isnan(z) or math.isnan(dof) or math.isinf(z):
        return z
    p = t_tail(z, dof)
    if p <= 0.0:
        return math.copysign(math.inf, z)
    return math.copysign(NormalDist().inv_cdf(1.0 - 0.5 * p), z)


def z_score(m, se, m_ref, se_ref):
    if math.isnan(m) or math.isnan(m_ref):
        return float("nan")
    combined = math.sqrt((0.0 if math.isnan(se) else se) ** 2 + (0.0 if math.isnan(se_ref) else se_ref) ** 2)
    if math.isnan(se) and math.isnan(se_ref):
        return float("nan")  # a single run on both sides: no spread to compare with
    if combined == 0:
        return 0.0 if m == m_ref else math.copysign(math.inf, m - m_ref)
    return (m - m_ref) / combined


# ---------------------------------------------------------------------------------------------
# Binary collision (the 1-D linear spring-dashpot of docs/physics.md): head-on, contact onset at
# `phase` of a step, the setting's integrator; e and t_c against the closed forms.

def damping_ratio(e):
    ln = math.log(e)
    return -ln / math.sqrt(math.pi ** 2 + ln * ln)


def collision(integrator, n, e, phase, clip):
    zeta = damping_ratio(e)
    t_c = math.pi / math.sqrt(1 - zeta * zeta)  # omega0 = 1
    dt = t_c / n
    x, v = -dt * (1.0 + phase), 1.0  # x: overlap; the contact starts after (1 + phase) steps

    def acc(x, v):
        if x <= 0:
            return 0.0
        a = -(x + 2 * zeta * v)
        return min(a, 0.0) if clip else a

    a = acc(x, v)
    t_in = 1.0 + phase
    touched = False
    for k in range(1, 100000):
        u = v + 0.5 * dt * a
        x = x + dt * u
        a = acc(x, u + 0.5 * dt * a if integrator == "predictor_verlet" else u)
        v = u + 0.5 * dt * a
        if x > 0:
            touched = True
        elif touched:
            t_out = k - x / v / dt  # free flight back to zero overlap, in steps
            return -v, (t_out - t_in) * dt / t_c
    return float("nan"), float("nan")


def collision_errors(setting):
    """Worst case over 40 contact phases of |e / e_target - 1| and |t / t_c - 1| (pairs), and the
    error of the phase-mean e (what a bed of many collisions at random phases realises)."""
    integrator = setting.get("numerics.integrator", "velocity_verlet")
    try:
        n = float(setting.get("numerics.steps_per_contact", "20"))
        e = float(setting.get("contact.restitution_pp", "0.58"))
    except ValueError:
        return float("nan"), float("nan"), float("nan")
    if float(setting.get("numerics.dt", "0")) > 0:
        return float("nan"), float("nan"), float("nan")  # a fixed dt: N differs per pair kind
    clip = setting.get("contact.clip_attraction", "false") == "true"
    target = e
    if clip:  # the clipped dashpot's own closed form (docs/physics.md)
        zeta = damping_ratio(e)
        target = e * math.exp(2 * zeta * math.asin(zeta) / math.sqrt(1 - zeta * zeta))
    worst_e = worst_t = sum_e = 0.0
    for k in range(40):
        e_k, t_k = collision(integrator, n, e, (k + 0.5) / 40, clip)
        worst_e = max(worst_e, abs(e_k / target - 1))
        sum_e += e_k
        if not clip:
            worst_t = max(worst_t, abs(t_k - 1))
    return worst_e, (worst_t if not clip else float("nan")), abs(sum_e / 40 / target - 1)


# ---------------------------------------------------------------------------------------------

def parse_step_costs(items):
    """KEY=VALUE=FACTOR strings to {(key, value): factor}; the value as canonical text has it."""
    out = {}
    for item in items or ():
        parts = item.rsplit("=", 1)
        kv = parts[0].split("=", 1) if len(parts) == 2 else []
        try:
            factor = float(parts[1]) if len(parts) == 2 else float("nan")
        except ValueError:
            factor = float("nan")
        if len(kv) != 2 or not kv[0] or not kv[1] or not (factor > 0 and math.isfinite(factor)):
            fail(f"--step-cost {item!r}: expected KEY=VALUE=FACTOR with a factor > 0 "
                 "(e.g. numerics.integrator=predictor_verlet=1.05)")
        out[(kv[0], kv[1])] = factor
    return out


def step_factor(setting, step_costs):
    f = 1.0
    for (k, v), factor in step_costs.items():
        if setting.get(k) == v:
            f *= factor
    return f


def parse_where(items):
    """--reference-setting KEY=VALUE items as {key: value text}."""
    out = {}
    for item in items or ():
        key, sep, value = item.partition("=")
        if not sep or not key or not value:
            fail(f"--reference-setting {item!r}: expected KEY=VALUE with a canonical parameter key "
                 "(e.g. numerics.steps_per_contact=20)")
        out[key] = value
    return out


def same_value(text, wanted):
    """A run's parameter text equals a wanted value: as numbers where both are numbers (20 = 20.0)."""
    if text == wanted:
        return True
    try:
        return float(text) == float(wanted)
    except (TypeError, ValueError):
        return False


def analyse(reference_path, paths, include_all=False, exclude=(), cost_basis="steps", step_costs=None,
            reference_where=None):
    """reference_path: one results.sqlite or a list of them, together holding one setting (the
    reference, its replicas split over several studies). reference_where {key: value}: the
    reference is the runs of those databases with these parameter values (a database that holds
    several settings, e.g. a confirmation study of a setting beside the one it replaces); the
    other runs of those databases are compared with it like any other."""
    if cost_basis not in ("steps", "wall"):
        fail(f"--cost {cost_basis!r}: expected steps or wall")
    step_costs = step_costs or {}
    reference_paths = [reference_path] if isinstance(reference_path, str) else list(reference_path)
    ref_runs = []
    where = reference_where or {}
    for path in reference_paths:
        runs = load_runs(path, include_all)
        if not runs:
            fail(f"no finished runs in the reference database {path}")
        if where:
            for key in where:
                if key not in runs[0]["params"]:
                    fail(f"--reference-setting {key}={where[key]}: {key} is not a parameter of the runs in {path} "
                         "(give a canonical key, as in a run's params.txt)")
            runs = [r for r in runs if all(same_value(r["params"].get(k), v) for k, v in where.items())]
            if not runs:
                fail(f"no finished runs in the reference database {path} with "
                     f"{', '.join(f'{k} = {v}' for k, v in where.items())}")
        ref_runs += runs
    ref_ids = {setting_id(r["setting"]) for r in ref_runs}
    if len(ref_ids) != 1:
        fail(f"the reference database{'s' if len(reference_paths) > 1 else ''} {', '.join(reference_paths)} hold"
             f"{'' if len(reference_paths) > 1 else 's'} {len(ref_ids)} settings; expected one (its replicas and "
             "density ratios)")
    reference = ref_runs[0]["setting"]
    by_setting = {}
    seen_keys = set()
    ref_keys = set()
    for r in ref_runs:
        if r["key"] not in ref_keys:
            ref_keys.add(r["key"])
            seen_keys.add(r["key"])
            by_setting.setdefault(setting_id(r["setting"]), []).append(r)
    for path in [p for p in paths if where or p not in reference_paths]:
        for r in load_runs(path, include_all):
            if r["key"] in seen_keys:
                continue  # the same run in two databases (a shared grid point)
            seen_keys.add(r["key"])
            by_setting.setdefault(setting_id(r["setting"]), []).append(r)
    ref_id = setting_id(reference)
    ratios = sorted({r["ratio"] for r in by_setting[ref_id]})

    def group_stats(runs):
        out = {}
        for ratio in ratios:
            rr = [r for r in runs if r["ratio"] == ratio]
            names = sorted({m for r in rr for m in r["metrics"]})
            for m in names:
                if m in exclude or m.split("@")[0].split("[")[0] in exclude:
                    continue
                out[(m, ratio)] = stats([r["metrics"].get(m, float("nan")) for r in rr])
        return out

    def cost(runs):
        reps = max(1, len({replica_of(r) for r in runs}))
        walls = [r["wall"] for r in runs]
        wall = sum(walls) / reps if walls and all(w is not None and w > 0 for w in walls) else float("nan")
        return wall, sum(r["steps"] for r in runs) / reps

    ref_stats = group_stats(by_setting[ref_id])
    ref_wall, ref_steps = cost(by_setting[ref_id])
    settings = []
    for sid, runs in by_setting.items():
        setting = dict(sid)
        st = group_stats(runs)
        wall, steps = cost(runs)
        rows = []
        for (m, ratio), (mean_s, se_s, n_s) in sorted(st.items(), key=lambda kv: (kv[0][0], kv[0][1])):
            if (m, ratio) not in ref_stats:
                continue
            mean_r, se_r, n_r = ref_stats[(m, ratio)]
            z = z_score(mean_s, se_s, mean_r, se_r)
            dof = welch_dof(se_s, n_s, se_r, n_r)
            rows.append({"metric": m, "ratio": ratio, "mean": mean_s, "stderr": se_s, "replicas": n_s,
                         "ref_mean": mean_r, "ref_stderr": se_r, "ref_replicas": n_r, "z": z, "dof": dof,
                         "z_normal": normal_equivalent(z, dof),
                         "relative": (mean_s - mean_r) / abs(mean_r) if mean_r and not math.isnan(mean_r) else float("nan"),
                         "headline": m in HEADLINE})
        finite = [abs(r["z"]) for r in rows if not math.isnan(r["z"])]
        # How many metrics noise alone puts beyond |z| = 2, from each one's degrees of freedom
        # (metrics without a spread estimate count at the normal rate).
        tails = [t_tail(INSIDE_NOISE, r["dof"]) if not math.isnan(r["dof"]) else NORMAL_TAIL
                 for r in rows if not math.isnan(r["z"])]
        expected = sum(tails)
        expected_sd = math.sqrt(sum(p * (1 - p) for p in tails))
        beyond = sum(1 for z in finite if z > INSIDE_NOISE)
        head = [r for r in rows if r["headline"] and not math.isnan(r["z"])]
        head_bound = NormalDist().inv_cdf(1.0 - FAMILY_ALPHA / (2 * len(head))) if head else float("nan")
        head_max = max((abs(r["z_normal"]) for r in head), default=float("nan"))
        head_worst = max(head, key=lambda r: abs(r["z_normal"]), default=None)
        if head_worst is not None and head_worst["z_normal"] == 0:
            head_worst = None
        worst = max(rows, key=lambda r: -1 if math.isnan(r["z"]) else abs(r["z"]), default=None)
        e_err, t_err, e_mean_err = collision_errors(setting)
        use_wall = cost_basis == "wall" and not math.isnan(wall) and not math.isnan(ref_wall) and ref_wall > 0
        ref_work = ref_steps * step_factor(reference, step_costs)
        work = steps * step_factor(setting, step_costs)
        settings.append({
            "label": label_of(setting, reference), "reference": sid == ref_id,
            "replicas": len({replica_of(r) for r in runs}), "ratios": sorted({r["ratio"] for r in runs}),
            "cost": (wall / ref_wall) if use_wall else (work / ref_work if ref_work else float("nan")),
            "cost_basis": "wall seconds" if use_wall else ("steps x step cost" if step_costs else "steps"),
            "wall_seconds": wall, "steps": steps,
            "max_abs_z": max(finite) if finite else float("nan"),
            "beyond_noise": beyond, "compared": len(finite),
            "beyond_expected": expected, "beyond_bound": expected + 2.0 * expected_sd,
            "worst_metric": f"{worst['metric']} (ratio {worst['ratio']:g})" if worst and finite and max(finite) > 0 else "",
            "every_within_2": bool(finite) and max(finite) <= INSIDE_NOISE,
            "headline_compared": len(head), "headline_max_z_normal": head_max, "headline_bound": head_bound,
            "headline_worst": f"{head_worst['metric']} (ratio {head_worst['ratio']:g})" if head_worst else "",
            "complete": sorted({r["ratio"] for r in runs}) == ratios,
            "inside_noise": (sorted({r["ratio"] for r in runs}) == ratios and bool(head) and head_max <= head_bound
                             and beyond <= expected + 2.0 * expected_sd),
            "restitution_error": e_err, "contact_time_error": t_err, "restitution_error_mean": e_mean_err,
            "metrics": rows})
    settings.sort(key=lambda s: (not s["reference"], s["cost"], s["label"]))
    return {"reference": ", ".join(reference_paths), "ratios": ratios, "settings": settings}


def fmt(x, spec=".3g"):
    return "" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, spec)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("databases", nargs="+", help="results.sqlite of the studies to compare")
    ap.add_argument("--reference", required=True, action="append",
                    help="results.sqlite whose one setting is the reference; repeat it for replicas split over studies")
    ap.add_argument("--reference-setting", action="append", default=[], metavar="KEY=VALUE",
                    help="the reference is the runs of the --reference databases with this parameter value "
                         "(canonical key, e.g. numerics.steps_per_contact=20); their other runs are compared; "
                         "repeatable")
    ap.add_argument("--format", default="table", choices=["table", "csv", "json"])
    ap.add_argument("--long", action="store_true", help="one row per setting, metric and ratio (csv, table)")
    ap.add_argument("--all", action="store_true", help="also the numerics' diagnostics (max_overlap, contacts)")
    ap.add_argument("--exclude", action="append", default=[], help="leave out this metric (or column); repeatable")
    ap.add_argument("--cost", default="steps", choices=["steps", "wall"],
                    help="cost from steps times --step-cost factors (default) or from recorded wall seconds")
    ap.add_argument("--step-cost", action="append", default=[], metavar="KEY=VALUE=FACTOR",
                    help="time per step of settings with KEY = VALUE relative to the default; repeatable")
    ap.add_argument("--out", help="write here instead of stdout")
    args = ap.parse_args(argv)
    result = analyse(args.reference, args.databases, args.all, set(args.exclude), args.cost,
                     parse_step_costs(args.step_cost), parse_where(args.reference_setting))
    out = io.StringIO()
    if args.format == "json":
        json.dump(result, out, indent=1, default=lambda x: None)
        out.write("\n")
    elif args.long:
        w = csv.writer(out, lineterminator="\n") if args.format == "csv" else None
        header = ["setting", "metric", "ratio", "mean", "stderr", "replicas", "ref_mean", "ref_stderr", "z", "dof",
                  "z_normal", "relative", "headline"]
        if w:
            w.writerow(header)
        else:
            out.write(f"{'setting':<44} {'metric':<36} {'ratio':>5} {'mean':>10} {'stderr':>9} {'ref':>10} "
                      f"{'ref se':>9} {'z':>7} {'z_norm':>7} {'rel':>7}  (* headline)\n")
        for s in result["settings"]:
            for r in s["metrics"]:
                vals = [s["label"], r["metric"], r["ratio"], r["mean"], r["stderr"], r["replicas"], r["ref_mean"],
                        r["ref_stderr"], r["z"], r["dof"], r["z_normal"], r["relative"], r["headline"]]
                if w:
                    w.writerow(["" if isinstance(v, float) and math.isnan(v) else v for v in vals])
                else:
                    out.write(f"{short(s['label'], 44):<44} {r['metric'][:36]:<36} {r['ratio']:>5g} {fmt(r['mean']):>10} "
                              f"{fmt(r['stderr']):>9} {fmt(r['ref_mean']):>10} {fmt(r['ref_stderr']):>9} "
                              f"{fmt(r['z'], '.2f'):>7} {fmt(r['z_normal'], '.2f'):>7} {fmt(r['relative'], '+.1%'):>7}"
                              f"{' *' if r['headline'] else ''}\n")
    else:
        header = ["setting", "cost", "cost_basis", "replicas", "max_abs_z", "inside_noise", "worst_metric",
                  "restitution_error", "contact_time_error", "beyond_noise", "compared", "beyond_expected",
                  "beyond_bound", "headline_max_z_normal", "headline_bound", "headline_worst", "headline_compared",
                  "every_within_2", "restitution_error_mean"]
        if args.format == "csv":
            w = csv.writer(out, lineterminator="\n")
            w.writerow(header)
            for s in result["settings"]:
                w.writerow([s["label"], fmt(s["cost"], ".6g"), s["cost_basis"], s["replicas"], fmt(s["max_abs_z"], ".4g"),
                            s["inside_noise"], s["worst_metric"], fmt(s["restitution_error"], ".4g"),
                            fmt(s["contact_time_error"], ".4g"), s["beyond_noise"], s["compared"],
                            fmt(s["beyond_expected"], ".4g"), fmt(s["beyond_bound"], ".4g"),
                            fmt(s["headline_max_z_normal"], ".4g"), fmt(s["headline_bound"], ".4g"), s["headline_worst"],
                            s["headline_compared"], s["every_within_2"], fmt(s["restitution_error_mean"], ".4g")])
        else:
            out.write(f"reference: {result['reference']} (density ratios {', '.join(f'{r:g}' for r in result['ratios'])})\n")
            out.write(f"{'setting':<48} {'cost':>6} {'reps':>4} {'head z':>6}/{'bound':<5} {'>2':>7} {'noise':>5}  "
                      f"{'verdict':<7} {'e worst':>7} {'e mean':>7} {'t_c err':>7}  worst headline metric\n")
            for s in result["settings"]:
                out.write(f"{short(s['label'], 48):<48} {fmt(s['cost'], '.3f'):>6} {s['replicas']:>4} "
                          f"{fmt(s['headline_max_z_normal'], '.2f'):>6}/{fmt(s['headline_bound'], '.2f'):<5} "
                          f"{str(s['beyond_noise']) + '/' + str(s['compared']):>7} "
                          f"{fmt(s['beyond_expected'], '.0f') + '+' + fmt(s['beyond_bound'] - s['beyond_expected'], '.0f'):>5}  "
                          f"{('inside' if s['inside_noise'] else 'OUT' if s['complete'] else 'partial'):<7} "
                          f"{fmt(s['restitution_error'], '.2%'):>7} {fmt(s['restitution_error_mean'], '.2%'):>7} "
                          f"{fmt(s['contact_time_error'], '.2%'):>7}  {s['headline_worst']}\n")
            basis = {s["cost_basis"] for s in result["settings"]}
            out.write(f"cost: relative to the reference, from {' and '.join(sorted(basis))}. head z: the largest "
                      "|z_normal| of the headline metrics, against the family-wise 5 % bound; >2: metrics beyond "
                      "|z| = 2, of those compared; noise: how many noise alone puts there (expected + 2 sd). Inside "
                      "noise: both within, at every density ratio of the reference (partial: a ratio missing).\n")
    if args.out:
        with open(args.out, "w") as f:
            f.write(out.getvalue())
    else:
        sys.stdout.write(out.getvalue())
    return 0


if __name__ == "__main__":
    sys.exit(main())
