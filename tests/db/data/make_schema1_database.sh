#!/bin/sh
# Regenerates schema1-tiny.* : a results database written by segwave at schema version 1 (the
# last commit before the observable registry, 62bf3ea), and that build's query output for it,
# for DatabaseMigration in tests/db/test_database.cpp. Run it only to replace these files with
# ones from another schema-1 build (the reason goes in the commit message).
# usage: make_schema1_database.sh STUDY_BINARY_AT_SCHEMA_1
set -eu
study=$1
here=$(cd "$(dirname "$0")" && pwd)
work=$(mktemp -d)
cp "$here/../../../examples/tiny.toml" "$work/"
(cd "$work" && "$study" run tiny.toml >/dev/null)
sqlite3 "$work/tiny-results/results.sqlite" "PRAGMA wal_checkpoint(TRUNCATE); VACUUM;"
cp "$work/tiny-results/results.sqlite" "$here/schema1-tiny.sqlite"
(cd "$work" && "$study" query fig2 tiny.toml --format csv) > "$here/schema1-tiny.fig2.csv"
(cd "$work" && "$study" query front tiny.toml --ratio 0.5 --format csv) > "$here/schema1-tiny.front-0.5.csv"
(cd "$work" && "$study" query profile tiny.toml --ratio 2 --format csv) > "$here/schema1-tiny.profile-2.csv"
rm -rf "$work"
