# Shared by the plot smoke tests (sourced): skip without matplotlib, run a command expecting
# success or failure, check that a file is a PNG. Sets `py`; clears and counts `fail`.
py=/usr/bin/python3
if [ ! -x "$py" ] || ! "$py" -c 'import matplotlib, numpy' 2>/dev/null; then
  echo "skipped: $py with matplotlib and numpy is not available"
  exit 77
fi
export MPLBACKEND=Agg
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
