#!/bin/sh
# Smoke test of scripts/speed_accuracy.py and plot_speed_accuracy.py on synthetic databases
# (tests/db/make_synthetic_accuracy_db.cpp): the close setting is inside noise, the far ones are
# not, on the metric that differs; the chart is a PNG; bad input fails with a message.
# usage: speed_accuracy_smoke.sh SYNTHETIC_TOOL SCRIPTS_DIR WORK_DIR
set -u
tool=$1 scripts=$2 work=$3
. "$(dirname "$0")/smoke_helpers.sh"
rm -rf "$work" && mkdir -p "$work" || exit 1
"$tool" "$work" || { echo "FAIL: could not write the synthetic databases"; exit 1; }
ref=$work/reference.sqlite steps=$work/steps.sqlite
expect() {  # description, grep pattern, file
  if grep -q -- "$2" "$3"; then echo "ok: $1"; else echo "FAIL: $1 (no '$2' in $3)"; cat "$3"; fail=1; fi
}
# The t tail behind the verdict against closed forms: dof 1 (Cauchy) P(|T| > t) = 1 - 2 atan(t) / pi,
# dof 2: 1 - t / sqrt(2 + t^2); a large dof tends to the normal tail (4.55 % beyond 2); the
# normal-equivalent z of a normal-like t is itself.
if PYTHONPATH="$scripts" "$py" -c '
import math, speed_accuracy as s
for t in (0.3, 1.0, 2.0, 5.0, 40.0):
    assert abs(s.t_tail(t, 1) - (1 - 2 * math.atan(t) / math.pi)) < 1e-13, t
    assert abs(s.t_tail(t, 2) - (1 - t / math.sqrt(2 + t * t))) < 1e-13, t
assert abs(s.t_tail(2.0, 1e7) - 0.0455002638963584) < 1e-7  # t tends to normal as 1/dof
assert abs(s.normal_equivalent(2.0, 1e7) - 2.0) < 1e-5 and abs(s.normal_equivalent(-3.0, 4) + 2.0543) < 1e-4
assert abs(s.welch_dof(1.0, 3, 1.0, 3) - 4.0) < 1e-12
'; then echo "ok: t tails"; else echo "FAIL: t tails"; fail=1; fi
run 0 "$py" "$scripts/speed_accuracy.py" --reference "$ref" "$steps" --format csv --out "$work/table.csv"
# setting,cost,cost_basis,replicas,max_abs_z,inside_noise,worst_metric,...
expect "the reference comes first, cost 1, inside noise" '^reference,1,steps,3,0,True' "$work/table.csv"
expect "N = 20 (0.2 standard errors off) is inside noise" '^numerics.steps_per_contact=20,0.2,steps,3,[0-9.e-]*,True,' "$work/table.csv"
expect "N = 10 (3 standard errors off) is not" '^numerics.steps_per_contact=10,0.1,steps,3,[0-9.e-]*,False,angle_of_repose' "$work/table.csv"
# ...,beyond_noise,compared,beyond_expected,beyond_bound,headline_max_z_normal,headline_bound,headline_worst,
# headline_compared,every_within_2,restitution_error_mean: 16 headline metrics (8 a ratio), bound Phi^-1(1 - 0.05/32) = 2.955
expect "N = 10: its headline angle of repose beyond the family-wise bound" '^numerics.steps_per_contact=10,.*,3\.[0-9]*,2\.955[0-9]*,angle_of_repose@late (ratio [0-9.]*),16,False,[0-9.e-]*$' "$work/table.csv"
expect "N = 20: the headline z well inside, every metric within 2" '^numerics.steps_per_contact=20,.*,0\.[0-9]*,2\.955[0-9]*,angle_of_repose@late (ratio [0-9.]*),16,True,[0-9.e-]*$' "$work/table.csv"
expect "N = 5 is not, on the angle of repose" '^numerics.steps_per_contact=5,0.05,steps,3,[0-9.e-]*,False,angle_of_repose' "$work/table.csv"
# The cost from the recorded wall seconds, and steps weighted by a per-step cost.
run 0 "$py" "$scripts/speed_accuracy.py" --reference "$ref" "$steps" --cost wall --format csv --out "$work/wall.csv"
expect "--cost wall: the reference's cost 1 from wall seconds" '^reference,1,wall seconds,3,0,True' "$work/wall.csv"
expect "--cost wall: N = 20" '^numerics.steps_per_contact=20,0.2,wall seconds,3,' "$work/wall.csv"
run 0 "$py" "$scripts/speed_accuracy.py" --reference "$ref" "$steps" --step-cost numerics.steps_per_contact=5=3 \
    --format csv --out "$work/weighted.csv"
expect "--step-cost: N = 5 costs 3x per step" '^numerics.steps_per_contact=5,0.15,steps x step cost,3,' "$work/weighted.csv"
expect "--step-cost: N = 10 unchanged" '^numerics.steps_per_contact=10,0.1,steps x step cost,3,' "$work/weighted.csv"
run 1 "$py" "$scripts/speed_accuracy.py" --reference "$ref" "$steps" --step-cost numerics.integrator=predictor_verlet
run 1 "$py" "$scripts/speed_accuracy.py" --reference "$ref" "$steps" --step-cost numerics.integrator=predictor_verlet=-1
run 0 "$py" "$scripts/speed_accuracy.py" --reference "$ref" "$steps" --format csv --long --out "$work/long.csv"
# ...,z,dof,z_normal,relative,headline: zero difference, 4 degrees of freedom (3 replicas a side)
expect "the long table has q_mean of both ratios, zero difference" '^numerics.steps_per_contact=5,q_mean@late,0.5,.*,0.0,[34]\.[0-9]*,0.0,0.0,False$' "$work/long.csv"
expect "the angle of repose is a headline metric, its z as a normal z" '^numerics.steps_per_contact=10,angle_of_repose@late,2.0,.*,3\.[0-9]*,[+0-9.e-]*,True$' "$work/long.csv"
expect "and the profile halves" 'q\[z<0\]@late' "$work/long.csv"
expect "and summary columns" ',q_inf,2.0,' "$work/long.csv"
if grep -q 'max_overlap' "$work/long.csv"; then echo "FAIL: diagnostics listed without --all"; fail=1; else echo "ok: no diagnostics"; fi
run 0 "$py" "$scripts/speed_accuracy.py" --reference "$ref" "$steps" --format json --out "$work/table.json"
expect "json has the restitution error" '"restitution_error"' "$work/table.json"
# Velocity Verlet's restitution error changes sign with the contact phase: at N = 5 the worst
# phase is 20 % off, the mean over phases (what a bed realises) 0.35 %.
expect "json has the phase-mean restitution error" '"restitution_error_mean": 0.00348' "$work/table.json"
run 0 "$py" "$scripts/plot_speed_accuracy.py" --reference "$ref" "$steps" --out "$work/chart.png"
check_png plot_speed_accuracy "$work/chart.png"
run 0 "$py" "$scripts/plot_speed_accuracy.py" --reference "$ref" "$steps" --metric angle_of_repose@late --out "$work/one.png"
run 1 "$py" "$scripts/plot_speed_accuracy.py" --reference "$ref" "$steps" --metric no_such_metric --out "$work/x.png"
# A reference split over two studies (3 + 3 replicas of one setting, other seeds): one reference of 6.
run 0 "$py" "$scripts/speed_accuracy.py" --reference "$ref" --reference "$work/reference-more.sqlite" "$steps" \
    --format csv --out "$work/six.csv"
expect "two reference databases: one reference of 6 replicas, cost 1" '^reference,1,steps,6,0,True' "$work/six.csv"
expect "and the settings graded against it" '^numerics.steps_per_contact=10,0.1,steps,3,' "$work/six.csv"
run 1 "$py" "$scripts/speed_accuracy.py" --reference "$ref" --reference "$steps" "$steps"   # two settings: not one reference
run 1 "$py" "$scripts/speed_accuracy.py" --reference "$work/missing.sqlite" "$steps"
run 1 "$py" "$scripts/speed_accuracy.py" --reference "$steps" "$ref"   # three settings: not a reference
# A reference picked out of a database of several settings (a confirmation study of a setting beside
# the one it replaces): N = 20 is the reference, its own database's N = 5 and N = 10 are graded
# against it (cost relative to N = 20's steps), and the separate reference database too.
run 0 "$py" "$scripts/speed_accuracy.py" --reference "$steps" --reference-setting numerics.steps_per_contact=20 \
    "$steps" "$ref" --format csv --out "$work/picked.csv"
expect "--reference-setting: N = 20 is the reference, cost 1" '^reference,1,steps,3,0,True' "$work/picked.csv"
expect "--reference-setting: N = 10 at half its steps" '^numerics.steps_per_contact=10,0.5,steps,3,' "$work/picked.csv"
expect "--reference-setting: N = 100 (the other database) graded against N = 20" '^numerics.steps_per_contact=100,5,steps,3,' "$work/picked.csv"
if [ "$(grep -c '^numerics.steps_per_contact=20,' "$work/picked.csv")" -ne 0 ]; then
  echo "FAIL: the picked reference is also listed as a setting"; fail=1; else echo "ok: the reference is listed once"; fi
run 1 "$py" "$scripts/speed_accuracy.py" --reference "$steps" --reference-setting numerics.steps_per_contact=7 "$steps"
run 1 "$py" "$scripts/speed_accuracy.py" --reference "$steps" --reference-setting no.such_key=1 "$steps"
run 1 "$py" "$scripts/speed_accuracy.py" --reference "$steps" --reference-setting numerics.steps_per_contact "$steps"
run 1 "$py" "$scripts/plot_speed_accuracy.py" --reference "$ref" "$ref" --out "$work/x.png"  # nothing to chart
[ -e "$work/x.png" ] && { echo "FAIL: a failed script wrote x.png"; fail=1; }
exit $fail
