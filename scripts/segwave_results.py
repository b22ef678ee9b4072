"""Shared by the plot scripts: open a segwave results database (<output>/results.sqlite)
read-only, or exit with a message naming the file and what is wrong."""
import pathlib
import sqlite3
import sys

APPLICATION_ID = 0x53475756  # "SGWV", set by db/database.cpp
SCHEMA_VERSION = 2  # reads schema 1 too: the columns it lacks are then missing (see has_column)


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


def run_params(db, key):
    """The run's canonical parameters (engine/params.cpp) as {key: text}; {} when not recorded."""
    row = db.execute("SELECT params_text FROM runs WHERE key = ?", (key,)).fetchone()
    out = {}
    for line in (row[0] if row and row[0] else "").splitlines():
        name, sep, value = line.partition(" = ")
        if sep:
            out[name.strip()] = value.strip()
    return out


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
