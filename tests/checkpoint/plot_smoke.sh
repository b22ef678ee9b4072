#!/bin/sh
# Smoke test of scripts/plot_cross_sections.py on a tiny generated run directory (CTest):
# usage: plot_smoke.sh MAKE_SNAPSHOT_RUN SCRIPT WORK_DIR [PYTHON]. Exit 77 (skipped) when the
# python lacks h5py, numpy or matplotlib.
set -eu
make_run=$1 script=$2 work=$3 python=${4:-/usr/bin/python3}
if ! "$python" -c "import h5py, numpy, matplotlib" 2>/dev/null; then
  echo "skipped: $python lacks h5py, numpy or matplotlib (Debian: python3-h5py python3-matplotlib)"
  exit 77
fi
rm -rf "$work"
mkdir -p "$work/empty"
"$make_run" "$work/run"

# The XDMF parses with a real XML parser and lists the four snapshots.
"$python" - "$work/run/snapshots/snapshots.xdmf" <<'PY'
import sys, xml.etree.ElementTree as ET
root = ET.parse(sys.argv[1]).getroot()
grids = root.findall("Domain/Grid/Grid")
assert root.tag == "Xdmf" and root.get("Version") == "3.0", root.attrib
assert len(grids) == 4, len(grids)
assert [g.find("Time").get("Value") for g in grids][0] == "0"
PY

fail() { echo "FAIL: $*"; exit 1; }
# Defaults, given the run directory.
"$python" "$script" "$work/run" --out "$work/fig4.png" || fail "default plot"
test -s "$work/fig4.png" || fail "no fig4.png"
# Chosen times and z, given the snapshot directory.
"$python" "$script" "$work/run/snapshots" --times 0 1 --z -0.005 0.005 --out "$work/custom.png" || fail "custom plot"
test -s "$work/custom.png" || fail "no custom.png"
# Clear errors.
if "$python" "$script" "$work/missing" --out "$work/x.png" 2>"$work/err"; then fail "a missing directory was accepted"; fi
grep -q "no such directory" "$work/err" || fail "unclear error for a missing directory: $(cat "$work/err")"
if "$python" "$script" "$work/empty" --out "$work/x.png" 2>"$work/err"; then fail "a directory without snapshots was accepted"; fi
grep -q "no snapshot" "$work/err" || fail "unclear error for no snapshots: $(cat "$work/err")"
test ! -e "$work/x.png" || fail "a figure was written despite the error"
echo "ok"
