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
