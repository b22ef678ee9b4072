#!/bin/sh
# Smoke test of scripts/plot_*.py on a synthetic database: each writes a PNG, and each fails
# with a message for a missing file and for a ratio without data.
# usage: plot_smoke.sh SYNTHETIC_DB_TOOL SCRIPTS_DIR WORK_DIR
set -u
tool=$1 scripts=$2 work=$3
. "$(dirname "$0")/smoke_helpers.sh"
rm -rf "$work" && mkdir -p "$work" || exit 1
db=$work/results.sqlite
"$tool" "$db" || { echo "FAIL: could not write the synthetic database"; exit 1; }
run 0 "$py" "$scripts/plot_fig2.py" "$db" --out "$work/fig2.png";          check_png plot_fig2 "$work/fig2.png"
run 0 "$py" "$scripts/plot_fig2.py" "$db" --logx --out "$work/fig2_log.png"; check_png plot_fig2 "$work/fig2_log.png"
run 0 "$py" "$scripts/plot_fig3.py" "$db" --ratio 2 --out "$work/fig3_2.png"; check_png plot_fig3 "$work/fig3_2.png"
run 0 "$py" "$scripts/plot_fig3.py" "$db" --ratio 0.5 --out "$work/fig3_05.png"; check_png plot_fig3 "$work/fig3_05.png"
run 0 "$py" "$scripts/plot_fig2.py" "$db" --mixing --out "$work/fig2_m.png"; check_png plot_fig2 "$work/fig2_m.png"
run 0 "$py" "$scripts/plot_fig3.py" "$db" --ratio 0.5 --quantity q --out "$work/fig3_q.png"; check_png plot_fig3 "$work/fig3_q.png"
run 0 "$py" "$scripts/plot_fig3.py" "$db" --ratio 2 --quantity c_large --out "$work/fig3_c.png"; check_png plot_fig3 "$work/fig3_c.png"
run 0 "$py" "$scripts/plot_fig3.py" "$db" --ratio 0.5 --ratio 1 --ratio 2 --ratio 3 --quantity c_large --out "$work/fig3_all.png"; check_png plot_fig3 "$work/fig3_all.png"
run 0 "$py" "$scripts/plot_fig2.py" "$db" --mixing-panel --error u --replicas --out "$work/fig2_u.png"; check_png plot_fig2 "$work/fig2_u.png"
run 0 "$py" "$scripts/plot_samples.py" "$db" --out "$work/angle.png";        check_png plot_samples "$work/angle.png"
run 0 "$py" "$scripts/plot_samples.py" "$db" --quantity q_excess_mean --ratio 2 --out "$work/qe.png"; check_png plot_samples "$work/qe.png"
run 1 "$py" "$scripts/plot_samples.py" "$db" --quantity no_such_thing --out "$work/x.png"
run 1 "$py" "$scripts/plot_samples.py" "$db" --ratio 0.7 --out "$work/x.png"
# A database written at schema 1 (tests/db/data): q_inf and q only, no error.
old=$work/schema1.sqlite
cp "$scripts/../tests/db/data/schema1-tiny.sqlite" "$old" || exit 1
run 0 "$py" "$scripts/plot_fig2.py" "$old" --out "$work/fig2_old.png";     check_png plot_fig2 "$work/fig2_old.png"
run 0 "$py" "$scripts/plot_fig2.py" "$old" --mixing-panel --error u --out "$work/fig2_old_u.png"; check_png plot_fig2 "$work/fig2_old_u.png"
run 0 "$py" "$scripts/plot_fig3.py" "$old" --ratio 2 --out "$work/fig3_old.png"; check_png plot_fig3 "$work/fig3_old.png"
run 1 "$py" "$scripts/plot_fig3.py" "$old" --ratio 2 --quantity c_large --out "$work/x.png"
run 0 "$py" "$scripts/plot_front.py" "$db" --out "$work/front.png";        check_png plot_front "$work/front.png"
run 0 "$py" "$scripts/plot_front.py" "$db" --ratio 0.5 --ratio 2 --out "$work/front_2.png"; check_png plot_front "$work/front_2.png"
for s in plot_fig2 plot_fig3 plot_front plot_samples; do
  extra=""; [ $s = plot_fig3 ] && extra="--ratio 2"
  run 1 "$py" "$scripts/$s.py" "$work/missing.sqlite" $extra --out "$work/x.png"
done
run 1 "$py" "$scripts/plot_fig3.py" "$db" --ratio 0.7 --out "$work/x.png"
run 1 "$py" "$scripts/plot_front.py" "$db" --ratio 0.7 --out "$work/x.png"
empty=$work/empty.sqlite
"$py" -c "import sqlite3,sys; sqlite3.connect(sys.argv[1]).execute('PRAGMA user_version=0')" "$empty"
run 1 "$py" "$scripts/plot_fig2.py" "$empty" --out "$work/x.png"
[ -e "$work/x.png" ] && { echo "FAIL: a failed script wrote x.png"; fail=1; }
exit $fail
