#!/bin/sh
# Smoke test of `granulard bench accuracy --quick --json`: the JSON parses, every scheme
# has rows, and on the smooth problems (oscillator phase and damped error, undamped gas
# energy drift) and on the collisions the error at the smallest dt of a scheme is below the
# error at its largest dt.
set -eu
out=$("$1" bench accuracy --quick --json)
printf "%s\n" "$out" | jq -e '
  (.rows | length) > 50 and
  ([.rows[].variant] | unique | length) == 8 and
  ([.rows[] | select(.ok and (.problem == "oscillator" or .problem == "gas"
        or .problem == "collision_undamped" or .problem == "collision_underdamped"))
    | select(.error != null)]
   | group_by(.problem + .metric + .variant)
   | all(.[]; (min_by(.dt).error) < (max_by(.dt).error))) and
  (.error_model | length) == 8 and
  .wall_seconds < 300
' >/dev/null || { printf "%s\n" "$out" | head -c 4000; echo; echo "accuracy smoke check failed"; exit 1; }
echo "accuracy quick study: ok"
