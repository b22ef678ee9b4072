"""Shared by the plot scripts: open a segwave results database (<output>/results.sqlite)
read-only, or exit with a message naming the file and what is wrong."""
import math
import pathlib
import sqlite3
import sys

APPLICATION_ID = 0x53475756  # "SGWV", set by db/database.cpp
SCHEMA_VERSION = 3  # reads schemas 1 and 2 too: the columns it lacks are then missing (see has_column)


def fail(message):
    sys.exit(f"{pathlib.Path(sys.argv[0]).name}: error: {message}")


def open_results(path):
    """The database read-only; exits with a message if it is missing or not a segwave one."""
    p = pathlib.Path(path)
    if not p.is_file():
        fail(f"no results database at {path}")
    try:
        db = sqlite3.connect(p.resolve().as_uri() + "?mode=ro", uri=True)
        app_id = db.execute("PRAGMA application_id").fetchone()[0]
        version = db.execute("PRAGMA user_version").fetchone()[0]
    except sqlite3.DatabaseError as e:
        fail(f"{path} is not a readable SQLite database ({e})")
    if app_id != APPLICATION_ID:
        fail(f"{path} is not a segwave results database")
    if version > SCHEMA_VERSION:
        fail(f"{path} has schema version {version}; this script understands up to {SCHEMA_VERSION}")
    return db


def has_column(db, table, column):
    """True when the table has the column (a schema-1 database lacks the registry's later ones)."""
    return any(row[1] == column for row in db.execute(f"PRAGMA table_info({table})"))


def runs_at(db, ratio):
    """[(key, replica)] of the runs at this density ratio (to a relative 1e-9, as `study query`)."""
    return db.execute("SELECT key, replica FROM runs WHERE abs(density_ratio - ?1) <= 1e-9 * abs(?1) "
                      "ORDER BY replica, key", (ratio,)).fetchall()


def ratios_with_samples(db):
    """The density ratios that have at least one recorded sample, ascending."""
    return [r[0] for r in db.execute("SELECT DISTINCT r.density_ratio FROM runs r JOIN samples s ON "
                                     "s.run_key = r.key ORDER BY r.density_ratio")]


def parse_params(text):
    """Canonical parameter text (engine/params.cpp: `key = value` lines; a run's params.txt, a
    checkpoint's segwave/params) as {key: text}."""
    out = {}
    for line in text.splitlines():
        name, sep, value = line.partition(" = ")
        if sep:
            out[name.strip()] = value.strip()
    return out


def run_params(db, key):
    """The run's canonical parameters (engine/params.cpp) as {key: text}; {} when not recorded."""
    row = db.execute("SELECT params_text FROM runs WHERE key = ?", (key,)).fetchone()
    return parse_params(row[0] if row and row[0] else "")


def sample_arrays(db, key, columns):
    """(t, {column: values}) of a run's samples in time order, NULL as NaN (numpy arrays)."""
    import numpy as np
    cols = "".join(f", {c}" for c in columns)
    rows = db.execute(f"SELECT time{cols} FROM samples WHERE run_key = ? ORDER BY idx", (key,)).fetchall()
    data = np.array([[np.nan if v is None else v for v in r] for r in rows], dtype=float).reshape(len(rows), 1 + len(columns))
    return data[:, 0], {c: data[:, 1 + j] for j, c in enumerate(columns)}


def profile_arrays(db, key, columns):
    """(t, z, {column: array [sample, slice]}) of a run's profile, NULL as NaN (numpy arrays)."""
    import numpy as np
    t = np.array([r[0] for r in db.execute("SELECT time FROM samples WHERE run_key = ? ORDER BY idx", (key,))], dtype=float)
    cols = "".join(f", {c}" for c in columns)
    rows = db.execute(f"SELECT sample_idx, slice_idx, z{cols} FROM profile WHERE run_key = ? "
                      "ORDER BY sample_idx, slice_idx", (key,)).fetchall()
    n_slices = 1 + max((r[1] for r in rows), default=-1)
    z = np.full(n_slices, np.nan)
    out = {c: np.full((len(t), n_slices), np.nan) for c in columns}
    for r in rows:
        z[r[1]] = r[2]
        for j, c in enumerate(columns):
            if r[3 + j] is not None and r[0] < len(t):
                out[c][r[0], r[1]] = r[3 + j]
    return t, z, out


def _mean(values):
    return sum(values) / len(values) if values else float("nan")


def _sd(values):
    if len(values) < 2:
        return float("nan")
    m = _mean(values)
    return math.sqrt(sum((v - m) ** 2 for v in values) / (len(values) - 1))


def plateau_table(db, names=("q_inf",)):
    """Fig. 2's numbers per density ratio over the done runs with a q_inf, ascending:
    [{"ratio", "runs", name: {"value", "stderr", "u_block", "u_replicas", "u", "per_run"}}].

    value: the mean over the runs; stderr: as `study query fig2` (replica sd / sqrt(n) for n >= 2,
    else the run's own standard error); u_block: the runs' block standard errors combined,
    sqrt(sum e^2) / n (the plain one where a run has none); u_replicas: replica sd / sqrt(n)
    (n >= 2); u: the larger of u_block and u_replicas (docs/results-method.md)."""
    names = [n for n in names if has_column(db, "summary", n)]
    cols = ", ".join(f"s.{n}, s.{n}_stderr, " + (f"s.{n}_block_stderr" if has_column(db, "summary", f"{n}_block_stderr")
                                                  else "NULL") for n in names)
    rows = db.execute(
        f"SELECT r.density_ratio, {cols} FROM runs r JOIN summary s ON s.run_key = r.key "
        "WHERE r.status = 'done' AND s.q_inf IS NOT NULL ORDER BY r.density_ratio, r.replica, r.key").fetchall()
    groups = []
    for row in rows:
        if not groups or groups[-1][0] != row[0]:
            groups.append((row[0], []))
        groups[-1][1].append(row[1:])
    nan = float("nan")
    out = []
    for ratio, runs in groups:
        entry = {"ratio": ratio, "runs": len(runs)}
        for k, n in enumerate(names):
            vals = [(r[3 * k], r[3 * k + 1], r[3 * k + 2]) for r in runs if r[3 * k] is not None]
            v = [x[0] for x in vals]
            errs = [x[2] if x[2] is not None else x[1] for x in vals]
            errs = [e for e in errs if e is not None]
            u_block = math.sqrt(sum(e * e for e in errs)) / len(v) if errs and v else nan
            u_replicas = _sd(v) / math.sqrt(len(v)) if len(v) >= 2 else nan
            stderr = u_replicas if len(v) >= 2 else (vals[0][1] if vals and vals[0][1] is not None else nan)
            finite = [e for e in (u_block, u_replicas) if not math.isnan(e)]
            entry[n] = {"value": _mean(v), "stderr": stderr, "u_block": u_block, "u_replicas": u_replicas,
                        "u": max(finite) if finite else nan, "per_run": v}
        out.append(entry)
    return out


def ratio_colour(plt, j, n):
    """The colour of the j-th of n density ratios in every plot (tab10, viridis beyond ten)."""
    cmap = plt.get_cmap("viridis" if n > 10 else "tab10")
    return cmap(j / max(1, n - 1)) if n > 10 else cmap(j)
