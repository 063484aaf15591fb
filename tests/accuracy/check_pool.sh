#!/bin/sh
# `granulard bench accuracy`'s --solver-tolerance is refused where it would be ignored or is
# out of the run request's bounds, and scripts/accuracy-pool pairs rows with Verlet seed by
# seed across files (two parts of one study: Verlet in one, implicit rows in both; a seed
# that cannot be built counts as no run, a failed one as tried but not run).
set -eu
granulard=$1
pool=$2
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
for args in "--solver-tolerance 1e-4" "--implicit --solver-tolerance 0.5" "--implicit --solver-tolerance -1"; do
  # shellcheck disable=SC2086
  if "$granulard" bench accuracy $args >"$dir/out" 2>&1; then echo "accepted: $args"; exit 1; fi
  grep -q -- "--solver-tolerance" "$dir/out" || { cat "$dir/out"; echo "no word of --solver-tolerance for: $args"; exit 1; }
done
cat >"$dir/a.json" <<'J'
{"solver_tolerance": 0.0001, "scenes": [{"scene": "spheres", "rows": [
 {"variant": "velocity_verlet", "safety": 0.25, "seeds": [
   {"seed": 1, "ok": true, "value": 70.0, "cpu_seconds": 200},
   {"seed": 2, "ok": true, "value": 72.0, "cpu_seconds": 200},
   {"seed": 3, "ok": true, "value": 71.0, "cpu_seconds": 200}]},
 {"variant": "implicit_damping", "safety": 0.5, "seeds": [
   {"seed": 1, "ok": true, "value": 69.0, "cpu_seconds": 40},
   {"seed": 2, "ok": false, "value": null, "cpu_seconds": 10, "failure": "overlap"},
   {"seed": 3, "ok": false, "value": null, "failure": "/grains/count: only 149 fit"}]}]}]}
J
cat >"$dir/b.json" <<'J'
{"solver_tolerance": 0.0001, "scenes": [{"scene": "spheres", "rows": [
 {"variant": "implicit_damping", "safety": 0.5, "seeds": [
   {"seed": 4, "ok": true, "value": 68.0, "cpu_seconds": 40}]},
 {"variant": "velocity_verlet", "safety": 0.25, "seeds": [
   {"seed": 4, "ok": true, "value": 71.0, "cpu_seconds": 200}]}]}]}
J
out=$("$pool" "$dir/a.json" "$dir/b.json")
# Seeds 1 and 4 pair: 69 - 70 = -1, 68 - 71 = -3: mean -2, SEM 1; Verlet 70, 71 on them.
printf "%s\n" "$out" | grep -q '| spheres | tol 0.0001 | 0.5 | 2 / 3 | 68.50 (0.50) | 70.50 (0.50) | -2.00 +- 1.00 (2) | 30 |' \
  || { printf "%s\n" "$out"; echo "accuracy-pool: wrong pairing"; exit 1; }
printf "%s\n" "$out" | grep -q 'Verlet at 0.25 on spheres: 4 seeds, mean 71.00' || { printf "%s\n" "$out"; exit 1; }
echo "accuracy pool: ok"
