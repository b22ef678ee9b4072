#!/bin/sh
# Smoke test of scripts/plot_*.py on a synthetic database: each writes a PNG, and each fails
# with a message for a missing file and for a ratio without data.
# usage: plot_smoke.sh SYNTHETIC_DB_TOOL SCRIPTS_DIR WORK_DIR
set -u
tool=$1 scripts=$2 work=$3
py=/usr/bin/python3
if [ ! -x "$py" ] || ! "$py" -c 'import matplotlib, numpy' 2>/dev/null; then
  echo "skipped: $py with matplotlib and numpy is not available"
  exit 77
fi
rm -rf "$work" && mkdir -p "$work" || exit 1
db=$work/results.sqlite
"$tool" "$db" || { echo "FAIL: could not write the synthetic database"; exit 1; }
fail=0
check_png() {  # name, file
  if [ "$(head -c 8 "$2" 2>/dev/null | od -An -c | tr -d ' ')" = '211PNG\r\n032\n' ]; then
    echo "ok: $1 wrote $2"
  else
    echo "FAIL: $1 did not write a PNG at $2"; fail=1
  fi
}
run() {  # expected: 0 or nonzero; then the command
  want=$1; shift
  out=$("$@" 2>&1); rc=$?
  if { [ "$want" = 0 ] && [ $rc -ne 0 ]; } || { [ "$want" != 0 ] && [ $rc -eq 0 ]; }; then
    echo "FAIL ($rc): $*"; echo "$out"; fail=1
  else
    echo "ok ($rc): $* ${out:+-> $(echo "$out" | tail -1)}"
  fi
}
export MPLBACKEND=Agg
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
