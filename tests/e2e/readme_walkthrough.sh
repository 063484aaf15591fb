#!/usr/bin/env bash
# Usage: readme_walkthrough.sh GRANULARD_BINARY SOURCE_DIR
#
# The end-to-end test: runs every ```sh block of README.md between the markers
# <!-- walkthrough:begin --> and <!-- walkthrough:end -->, as written, against the real
# daemon on a free loopback port with a fresh database in a temporary directory; checks
# what each step produced; then restarts the daemon on the same database and checks the
# runs are still there.
#
# The one change made to the README's commands: the port 8080 (in "--port 8080" and
# "127.0.0.1:8080") becomes the free port, and GRANULARD_URL points there. In the temporary directory,
# build/bin/granulard runs the binary under test and clients/ is the source tree's.
# Every step has a time limit, so a hung daemon fails the test instead of hanging CI.
# E2E_KEEP=1 keeps the temporary directory; E2E_TRACE=1 also records when each command ran.
set -euo pipefail

bin=${1:?usage: readme_walkthrough.sh GRANULARD_BINARY SOURCE_DIR}
src=${2:?usage: readme_walkthrough.sh GRANULARD_BINARY SOURCE_DIR}
bin=$(realpath "$bin") src=$(realpath "$src")
budget=${E2E_WALKTHROUGH_TIMEOUT:-65}   # seconds for the whole README

fail() { printf 'FAIL: %s\n' "$*" >&2; exit 1; }
note() { printf -- '--- [%ss] %s\n' "$SECONDS" "$*"; }

work=$(mktemp -d "${TMPDIR:-/tmp}/granulard-e2e.XXXXXX")
cleanup() {
  local pid
  if [ -f "$work/daemon.pids" ]; then
    while read -r pid; do kill -TERM "$pid" 2>/dev/null || true; done <"$work/daemon.pids"
    sleep 0.5
    while read -r pid; do kill -KILL "$pid" 2>/dev/null || true; done <"$work/daemon.pids"
  fi
  if [ "${E2E_KEEP:-0}" = 1 ]; then echo "kept $work"; else rm -rf "$work"; fi
}
trap cleanup EXIT

# ---- the walk-through, from README.md ----
awk '
  /<!-- walkthrough:begin -->/ { inside = 1; next }
  /<!-- walkthrough:end -->/ { inside = 0; next }
  inside && /^```sh[[:space:]]*$/ { code = 1; blocks++; print "# --- block " blocks; next }
  inside && code && /^```[[:space:]]*$/ { code = 0; next }
  inside && code { print }
  END { if (blocks == 0) exit 1 }
' "$src/README.md" >"$work/readme.sh" || fail "no \`\`\`sh blocks between the walk-through markers in README.md"
grep -c -- '--port 8080' "$work/readme.sh" | grep -qx 1 \
  || fail "README.md's walk-through must start the daemon once, with --port 8080"
if grep -v -e '--port 8080' -e '127\.0\.0\.1:8080' "$work/readme.sh" | grep -q 8080; then
  fail "README.md's walk-through names port 8080 other than as --port 8080 or 127.0.0.1:8080"
fi

# A free loopback port: nothing answers on it (the daemon start below retries on a clash).
free_port() {
  local p
  for _ in $(seq 50); do
    p=$((20000 + RANDOM % 40000))
    if ! (exec 3<>"/dev/tcp/127.0.0.1/$p") 2>/dev/null; then echo "$p"; return; fi
  done
  fail "no free loopback port found"
}
port=$(free_port)
export GRANULARD_URL="http://127.0.0.1:$port"
unset GRANULARD_TOKEN

mkdir -p "$work/build/bin"
ln -s "$src/clients" "$work/clients"
# build/bin/granulard: records its pid (the test stops every daemon it started), then
# becomes the binary under test.
cat >"$work/build/bin/granulard" <<EOF
#!/bin/sh
echo \$\$ >>'$work/daemon.pids'
exec '$bin' "\$@"
EOF
chmod +x "$work/build/bin/granulard"

{
  cat <<'EOF'
set -euo pipefail
trap 'echo "walk-through: this command failed (exit $?): $BASH_COMMAND" >&2' ERR
EOF
  # E2E_TRACE=1: the time each README command started, in walkthrough.trace.
  if [ "${E2E_TRACE:-0}" = 1 ]; then
    cat <<'EOF'
exec {trace_fd}>walkthrough.trace; BASH_XTRACEFD=$trace_fd; PS4='+ $EPOCHREALTIME '; set -x
EOF
  fi
  sed -e "s/--port 8080/--port $port/" -e "s/127\.0\.0\.1:8080/127.0.0.1:$port/g" "$work/readme.sh"
  # What the checks below need from the walk-through's shell.
  cat <<'EOF'
printf 'drum=%q\nheap=%q\ncrash=%q\nlong=%q\n' "$drum" "$heap" "$crash" "$long" >walkthrough.vars
EOF
} >"$work/walkthrough.sh"

note "README walk-through ($(grep -c '^# --- block' "$work/readme.sh") blocks), daemon on port $port, in $work"
cd "$work"
start=$SECONDS
rc=0
# The client scripts' scratch folders go to a folder of their own, which must end empty.
mkdir "$work/tmp"
TMPDIR="$work/tmp" timeout -k 5 "$budget" bash "$work/walkthrough.sh" >"$work/walkthrough.log" 2>&1 || rc=$?
cat "$work/walkthrough.log"
if [ "$rc" != 0 ] && [ -f granulard.log ]; then echo "--- granulard.log (last lines)"; tail -n 30 granulard.log; fi
[ "$rc" != 124 ] || fail "the walk-through took longer than ${budget}s"
[ "$rc" = 0 ] || fail "the walk-through stopped with exit code $rc (see above)"
note "walk-through ran in $((SECONDS - start)) s"
left=$(find "$work/tmp" -mindepth 1 -maxdepth 1 -printf '%f ')
[ -z "$left" ] || fail "the client scripts left scratch folders behind: $left"
drum="" heap="" crash="" long=""
# shellcheck source=/dev/null
. "$work/walkthrough.vars"
for v in drum heap crash long; do [ -n "${!v}" ] || fail "the walk-through did not set \$$v"; done

C="$src/clients"
export GRANULARD_TIMEOUT=10

# ---- each step's output ----
# The checks read the daemon's answers with plain curl (one process per answer, cheap),
# and the clients only where the client itself is under test.
get() {  # PATH FILE
  local auth=()
  [ -z "${GRANULARD_TOKEN:-}" ] || auth=(-H "Authorization: Bearer $GRANULARD_TOKEN")
  curl -sS --max-time 10 "${auth[@]}" -o "$2" -w '%{http_code}' "$GRANULARD_URL$1" | grep -qx 200 \
    || fail "GET $1 failed"
}
for v in drum heap crash long; do get "/runs/${!v}" "run_$v.json"; done
field() { jq -r "$2" "run_$1.json"; }  # RUN_VARIABLE JQ_FILTER
for v in drum heap; do
  [ "$(field $v .status)" = succeeded ] || fail "the $v run ${!v} is $(field $v .status), not succeeded"
done
[ "$(field crash .status)" = failed ] || fail "the crashing run $crash is $(field crash .status), not failed"
[ "$(field long .status)" = cancelled ] || fail "run $long is $(field long .status), not cancelled"

# Exit codes, as the README printed them: refused (3), failed (1), cancelled (5), in order.
codes=$(grep -o '^exit code [0-9]*$' walkthrough.log | awk '{print $3}' | paste -sd' ')
[ "$codes" = "3 1 5" ] || fail "exit codes of the refused, failed and cancelled runs: '$codes', expected '3 1 5'"
grep -q '^submit: daemon answered 4[0-9][0-9]: ".*"' walkthrough.log \
  || fail "the refused submit did not quote the daemon's detail on stderr"

# CSV: a header naming the time and value columns, then one numeric row per sample; as many
# rows as the JSON form of the same series has points.
check_csv() {  # FILE RUN NAME
  local file=$1 run=$2 name=$3 header rows points
  [ -s "$file" ] || fail "$file is missing or empty"
  header=$(head -n 1 "$file" | tr -d '\r')
  [[ $header =~ ^t(_sim)?,[a-z_]+ ]] || fail "$file: header '$header' does not start with t,<value>"
  rows=$(($(wc -l <"$file") - 1))
  [ "$rows" -ge 3 ] || fail "$file has $rows data rows, expected at least 3"
  awk -F, -v n="$(awk -F, 'NR == 1 {print NF}' "$file")" 'NR > 1 {
      if (NF != n) { print FILENAME ": row " NR " has " NF " fields, the header " n; bad = 1 }
      for (i = 1; i <= NF; i++) if ($i !~ /^-?[0-9.]+([eE][-+]?[0-9]+)?$/) { print FILENAME ": row " NR ": not a number: " $i; bad = 1 } }
      END { exit bad }' "$file" || fail "$file is not a numeric table"
  get "/runs/$run/observables/$name" "$name.json"
  points=$(jq '.points | length' "$name.json")
  [ "$rows" = "$points" ] || fail "$file has $rows rows but the JSON series has $points points"
  echo "$file: $rows rows, columns $header"
}
check_csv theta.csv "$drum" theta
check_csv heap_mass.csv "$heap" heap_mass
# Downsampling on the server: at most max_points rows.
"$C/observables" "$drum" theta --max-points 2 -o theta_2.csv
down=$(($(wc -l <theta_2.csv) - 1))
if [ "$down" -lt 1 ] || [ "$down" -gt 2 ]; then fail "--max-points 2 gave $down rows"; fi

# SVG: well-formed XML with an <svg> root; plots have a title and drawn data, snapshots one
# disk per sphere (composite grains are five disks each).
svg_count() { xmllint --xpath "count($2)" "$1"; }
check_svg() {  # FILE
  [ -s "$1" ] || fail "$1 is missing or empty"
  xmllint --noout "$1" || fail "$1 is not well-formed XML"
  [ "$(svg_count "$1" "/*[local-name()='svg']")" = 1 ] || fail "$1: the root element is not <svg>"
}
for f in theta.svg heap_mass.svg; do
  check_svg "$f"
  [ "$(svg_count "$f" "//*[local-name()='text']")" -ge 4 ] || fail "$f has no axis labels or title"
  [ "$(svg_count "$f" "//*[local-name()='path' or local-name()='polyline']")" -ge 1 ] || fail "$f draws no line"
  echo "$f: well-formed, $(svg_count "$f" "//*[local-name()='text']") text elements"
done
# Snapshots: one disk per sphere, grains' and walls' (the run's summary counts both); every
# composite grain of the drum is five disks.
check_snapshot() {  # FILE RUN_VARIABLE
  local disks spheres
  check_svg "$1"
  disks=$(svg_count "$1" "//*[local-name()='circle']")
  spheres=$(field "$2" '.summary.spheres + .summary.wall_spheres')
  [ "$disks" = "$spheres" ] || fail "$1 has $disks disks, the run has $spheres spheres"
  echo "$1: well-formed, $disks disks"
}
check_snapshot drum.svg drum
[ "$(field drum '.summary.spheres == 5 * .params.grains.count')" = true ] \
  || fail "the drum has $(field drum .summary.spheres) grain spheres, expected 5 per grain"
check_snapshot heap.svg heap

# The runs list: every run, with its status.
"$C/runs" >runs.before
grep -q "^$drum  succeeded  drum  composite" runs.before || fail "runs does not list $drum as a succeeded composite drum run"
grep -q "^$heap  succeeded  heap  sphere" runs.before || fail "runs does not list $heap as a succeeded sphere heap run"
grep -q "^$long  cancelled" runs.before || fail "runs does not list $long as cancelled"
[ "$("$C/runs" --status succeeded | wc -l)" = 2 ] || fail "runs --status succeeded does not give exactly the two runs"
"$C/runs" --page-size 1 | diff runs.before - || fail "runs over pages of one differs from the one-page list (above)"
# The sqlite3 queries in the README saw the runs too.
grep -q "^$drum|drum|succeeded$" walkthrough.log || fail "the README's first sqlite3 query did not list $drum"
grep -Eq "^$drum\|[-0-9.e]+\|[-0-9.e]+$" walkthrough.log \
  || fail "the README's second sqlite3 query did not give omega and theta_mean_deg of $drum"

# ---- restart: stop the daemon (SIGTERM), start it again on the same database ----
sanitizer_report() { grep -E 'AddressSanitizer|LeakSanitizer|runtime error:' "$1"; }
note "restarting the daemon"
pid=$(head -n 1 daemon.pids)
kill -TERM "$pid"
for _ in $(seq 100); do kill -0 "$pid" 2>/dev/null || break; sleep 0.2; done
! kill -0 "$pid" 2>/dev/null || fail "the daemon did not exit within 20 s of SIGTERM"
note "stopped"
if sanitizer_report walkthrough.log || sanitizer_report granulard.log; then
  fail "the daemon reported a sanitizer error (above)"
fi
# This time with a token: the clients send GRANULARD_TOKEN as a Bearer token.
build/bin/granulard serve --host 127.0.0.1 --port "$port" --db granulard.db --token e2e-secret >daemon2.log 2>&1 &
pid=$!
export GRANULARD_TOKEN=e2e-secret
"$C/status" --wait 20 >/dev/null || { cat daemon2.log; fail "the restarted daemon does not answer"; }
rc=0; GRANULARD_TOKEN="" "$C/runs" 2>no_token.err >/dev/null || rc=$?
[ "$rc" = 3 ] || fail "runs without the token: exit code $rc, expected 3 (the daemon refuses)"
note "restarted"
"$C/runs" >runs.after
diff runs.before runs.after || fail "the runs listed after the restart differ (above)"
"$C/observables" "$drum" theta -o theta.after.csv
cmp theta.csv theta.after.csv || fail "theta of $drum differs after the restart"
echo "after the restart: $(wc -l <runs.after) runs, identical list and series; without the token: $(cat no_token.err)"

# A sweep (with the token, so POSTs carry it too): two tiny heaps, the heap mass against the
# number of grains dropped; each CSV value is the run's own summary value.
"$C/sweep" --scenario heap --seed 3 --preset quick --model sphere --platform-length 30 --set integrator.safety=0.5 \
  --param grains.count --values 2,3 --summary heap_mass --timeout 40 -o sweep.csv 2>sweep.err \
  || { cat sweep.err; fail "sweep failed"; }
[ "$(head -n 1 sweep.csv)" = "grains.count,heap_mass,run_id,status" ] || fail "sweep.csv header: $(head -n 1 sweep.csv)"
[ "$(wc -l <sweep.csv)" = 3 ] || fail "sweep.csv has $(wc -l <sweep.csv) lines, expected a header and 2 rows"
while IFS=, read -r count mass id st; do
  [ "$st" = succeeded ] || fail "sweep run $id (count $count) is $st"
  get "/runs/$id" sweep_run.json
  [ "$(jq -r '"\(.params.grains.count) \(.summary.heap_mass)"' sweep_run.json)" = "$count $mass" ] \
    || fail "sweep row '$count,$mass' does not match run $id"
done < <(tail -n +2 sweep.csv)
echo "sweep.csv: $(tail -n +2 sweep.csv | paste -sd' ')"

note "stopping the restarted daemon"
kill -TERM "$pid"
rc=0; timeout 20 tail --pid="$pid" -f /dev/null || fail "the restarted daemon did not exit within 20 s of SIGTERM"
wait "$pid" || rc=$?
if sanitizer_report daemon2.log; then fail "the daemon reported a sanitizer error (above)"; fi
[ "$rc" = 0 ] || { cat daemon2.log; fail "the daemon exited with code $rc after SIGTERM, expected 0"; }
note "PASS in $((SECONDS - start)) s"
