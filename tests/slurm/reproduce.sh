#!/usr/bin/env bash
# granulard reproduce --url: the smoke plan submitted to a daemon (local executor, or Slurm on
# the test cluster of cluster.sh), interrupted and rerun.
#   1. reproduce --only theta_omega (6 runs) is killed (kill -9) once 3 runs have finished;
#   2. the whole plan (9 runs) is run again: the 6 runs from before are found by their
#      Idempotency-Key (none submitted twice), 3 are new;
#   3. the daemon holds exactly 9 runs, each submitted once (slurm: one job each), and the
#      report's data (CSV, figures) are byte-identical to the in-process reproduce's;
#   4. (local) the daemon answers 422 naming /execution/slurm to a run asking for Slurm options.
# Usage: reproduce.sh local|slurm GRANULARD [PORT]
set -euo pipefail
mode=${1:?local|slurm}; bin=${2:?granulard binary}; port=${3:-26837}
here=$(cd "$(dirname "$0")" && pwd)

# shellcheck source=tests/slurm/lib.sh
. "$here/lib.sh"
URL_d=''  # set by daemon()
if [ "$mode" = slurm ]; then
  start_cluster "$port"
  executor=(--executor slurm --workers 4 --slurm-poll 0.3)
else
  dir=$(mktemp -d); pids=(); trap cleanup EXIT
  executor=(--workers 1)
fi
seeds=3
plan=(--preset smoke --seeds "$seeds")

"$bin" reproduce "${plan[@]}" --out "$dir/ref" >"$dir/ref.log" 2>&1 || { cat "$dir/ref.log" >&2; fail "in-process reproduce"; }
lap in-process

daemon d "$dir/d.db" "${executor[@]}"
"$bin" reproduce "${plan[@]}" --only theta_omega --url "$URL_d" --out "$dir/first" >"$dir/first.log" 2>&1 &
first=$!; pids+=("$first")
for _ in $(seq 1200); do
  grep -q '^  \[3/' "$dir/first.log" && break
  kill -0 "$first" 2>/dev/null || { cat "$dir/first.log" >&2; fail "the first reproduce ended before its third run"; }
  sleep 0.1
done
# On an idle machine the smoke plan can finish between two polls: then there is nothing to
# kill, and the rerun below finds every run done.
kill -9 "$first" 2>/dev/null || true; wait "$first" 2>/dev/null || true
runs() { curl -sf "$URL_d/runs?page_size=500" | jq -c '[.runs[] | {id, status}]'; }
done_at_kill=$(runs | jq '[.[] | select(.status == "succeeded")] | length')
[ "$(runs | jq length)" = 6 ] || fail "the first reproduce submitted $(runs | jq length) runs, wanted 6"
echo "killed the first reproduce with $done_at_kill of its 6 runs finished"
lap interrupted

"$bin" reproduce "${plan[@]}" --url "$URL_d" --out "$dir/again" >"$dir/again.log" 2>&1 || { cat "$dir/again.log" >&2; fail "the rerun"; }
line=$(grep '^reproduce: 9 runs at' "$dir/again.log") || fail "the rerun did not say what it found"
echo "$line"
[[ "$line" == *": 6 submitted before ("*" of them finished), 3 new" ]] || fail "the rerun did not find the 6 runs from before"
before=$(sed -E 's/.*\(([0-9]+) of them finished\).*/\1/' <<<"$line")
[ "$before" -ge "$done_at_kill" ] || fail "the rerun found $before finished runs, $done_at_kill had finished"
[ "$(runs | jq length)" = 9 ] || fail "the daemon holds $(runs | jq length) runs, wanted 9"
for id in $(runs | jq -r '.[].id'); do
  [ "$(status "$URL_d" "$id")" = succeeded ] || fail "run $id: $(status "$URL_d" "$id")"
  [ "$(count "$URL_d" "$id" submitted)" = 1 ] || fail "run $id was submitted twice"
  if [ "$mode" = slurm ]; then
    [ "$(count "$URL_d" "$id" job_submitted)" = 1 ] || fail "run $id ran in more than one job"
  else
    [ "$(count "$URL_d" "$id" started)" = 1 ] || fail "run $id was started twice"
  fi
done
lap rerun

# The report from the daemon's store is the in-process report, but for wall times.
for f in "$dir"/ref/*.csv "$dir"/ref/*.svg; do
  name=$(basename "$f")
  if [ "$name" = drum_runs.csv ]; then  # each run's wall time differs: the column named wall_seconds
    wall=$(head -1 "$f" | tr , '\n' | grep -n -x wall_seconds | cut -d: -f1)
    [ -n "$wall" ] || fail "$name has no wall_seconds column"
    cmp -s <(cut -d, -f"$wall" --complement "$f") <(cut -d, -f"$wall" --complement "$dir/again/$name") || fail "$name differs"
  else
    cmp -s "$f" "$dir/again/$name" || fail "$name differs from the in-process reproduce's"
  fi
done
if [ "$mode" = local ]; then  # a local daemon refuses Slurm job options rather than ignore them
  answer=$(curl -s -w '\n%{http_code}' -X POST "$URL_d/runs" -H 'Content-Type: application/json' \
    -d '{"scenario":"drum","execution":{"slurm":{"partition":"debug"}}}')
  [ "$(tail -1 <<<"$answer")" = 422 ] || fail "a local daemon's answer to /execution/slurm: $answer"
  head -1 <<<"$answer" | jq -e '.errors[0].pointer == "/execution/slurm"' >/dev/null ||
    fail "a local daemon's 422 does not name /execution/slurm: $answer"
fi
echo "reproduce --url ($mode): all cases passed"
