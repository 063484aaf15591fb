#!/bin/sh
# `granulard bench stored`: refused options name the option (exit 2); a missing database, run
# or checkpoint is refused with the reason, and a run's checkpoint at its very end with the
# option that takes the one before (--back 1). The run is a tiny drum, `granulard run --db`,
# whose checkpoints are one every 30 s and one at the end: only the end here, so stepping an
# earlier one is not covered (docs/implicit.md uses it on fig. 2's run).
set -eu
bin=$1
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
fail() { echo "bench stored check failed: $*"; exit 1; }
expect2() {  # expect2 NEEDLE ARGS...: exit 2 and NEEDLE in the message
  needle=$1; shift
  set +e
  err=$("$bin" bench stored "$@" 2>&1 >/dev/null)
  rc=$?
  set -e
  [ "$rc" -eq 2 ] || fail "'$*' exit $rc, not 2"
  printf "%s" "$err" | grep -q -- "$needle" || fail "'$*': the message does not say '$needle': $err"
}
expect2 "--db" --steps 5
expect2 "no database" --db "$dir/none.db"
expect2 "--steps" --db "$dir/none.db" --steps 0
expect2 "--back" --db "$dir/none.db" --back -1
printf '%s' '{"scenario": "drum", "preset": "quick", "grains": {"count": 20}, "duration": {"revolutions": 0.01}}' >"$dir/run.json"
"$bin" run "$dir/run.json" --db "$dir/run.db" >/dev/null 2>&1 || fail "the tiny drum did not run"
expect2 "had ended" --db "$dir/run.db"
expect2 "no run" --db "$dir/run.db" --run nosuchrun
expect2 "no checkpoint 5 back" --db "$dir/run.db" --back 5
