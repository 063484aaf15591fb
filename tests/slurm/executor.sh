#!/usr/bin/env bash
# granulard serve --executor slurm on the test cluster (cluster.sh), against the local executor:
#   identical  a run through Slurm has observables bit-identical to the same run run locally
#   kill       a job killed mid-run (scancel --signal=KILL) is recorded as job_lost, resubmitted,
#              resumes from its checkpoint and still ends bit-identical
#   many       20 runs submitted at once queue on the node and all complete
#   restart    a daemon killed with kill -9 while jobs run is restarted, reattaches to them
#              (no job_lost, no second job) and their runs end bit-identical, events gapless
#   cancel     cancel of a job still pending in Slurm and of a running one
# Usage: executor.sh GRANULARD [PORT]; prints each case's wall time.
set -euo pipefail
bin=${1:?granulard binary}; port=${2:-26827}
here=$(cd "$(dirname "$0")" && pwd)
dir=$(mktemp -d)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill -9 "$p" 2>/dev/null || true; done
  "$here/cluster.sh" stop "$dir"
  rm -rf "$dir"
}
trap cleanup EXIT
eval "export $("$here/cluster.sh" start "$dir/cluster" "$port")"

fail() { echo "FAIL: $*" >&2; exit 1; }
t_start=$(date +%s.%N)
lap() { local now; now=$(date +%s.%N); printf 'case %-9s %6.1f s\n' "$1" "$(echo "$now - $t_start" | bc)"; t_start=$now; }

# daemon NAME DB ARGS...: starts granulard serve, sets URL_<NAME> and PID_<NAME>.
URL_local='' PID_local='' URL_slurm='' PID_slurm=
daemon() {
  local name=$1 db=$2; shift 2
  "$bin" serve --port 0 --db "$db" --checkpoint-seconds 0.3 --heartbeat-ms 200 "$@" >"$dir/$name.log" 2>&1 &
  local pid=$!
  pids+=("$pid")
  for _ in $(seq 100); do
    local url; url=$(grep -o 'http://[^ ]*' "$dir/$name.log" | head -1 || true)
    if [ -n "$url" ]; then printf -v "URL_$name" %s "$url"; printf -v "PID_$name" %s "$pid"; return; fi
    sleep 0.1
  done
  cat "$dir/$name.log" >&2; fail "daemon $name did not start"
}
scene() {  # sim_time seed: a drum of 20 composite grains (tests/service/harness.hpp's tiny_drum)
  printf '{"scenario":"drum","preset":"quick","seed":%s,"grains":{"model":"composite","count":20},"drum":{"diameter":50,"omega":0.05,"settle_max_time":0.5},"duration":{"sim_time":%s},"sampling":{"interval":0.05}}' "$2" "$1"
}
submit() {  # url body -> run id
  curl -sf -X POST "$1/runs" -H 'Content-Type: application/json' -d "$2" | jq -r .id
}
status() { curl -sf "$1/runs/$2" | jq -r .status; }
wait_status() {  # url id wanted seconds
  for _ in $(seq $(( $4 * 5 ))); do
    local s; s=$(status "$1" "$2" || echo "?")
    [ "$s" = "$3" ] && return 0
    case "$s" in succeeded|failed|cancelled) [ "$s" = "$3" ] || break ;; esac
    sleep 0.2
  done
  curl -s "$1/runs/$2" >&2; fail "run $2: status $(status "$1" "$2"), wanted $3"
}
events() {  # url id: every event of the run, paged, as {"events": [...]}
  local after=0 page n all='[]'
  while :; do
    page=$(curl -sf "$1/runs/$2/events?limit=1000&after=$after") || fail "events of $2"
    all=$(jq -c --argjson a "$all" '$a + .events' <<<"$page")
    n=$(jq '.events | length' <<<"$page")
    [ "$n" -lt 1000 ] && break
    after=$(jq '.events | last | .seq' <<<"$page")
  done
  jq -c '{events: .}' <<<"$all"
}
count() { events "$1" "$2" | jq "[.events[] | select(.type == \"$3\")] | length"; }
job_of() { events "$1" "$2" | jq -r '[.events[] | select(.type == "job_submitted")] | last | .payload.job_id'; }
observables() {  # url id -> every series' points, one JSON document
  local names; names=$(curl -sf "$1/runs/$2/observables" | jq -r '.observables[] | select(.has_samples) | .name')
  [ -n "$names" ] || fail "run $2 has no observables"
  for n in $names; do printf '%s ' "$n"; curl -sf "$1/runs/$2/observables/$n" | jq -c .points; done
}
same_as_reference() {  # url id
  observables "$1" "$2" >"$dir/obs-$2"
  cmp -s "$dir/obs-$2" "$dir/obs-ref" || fail "run $2: observables differ from the local executor's"
}
gapless() {  # url id: versions 1..N, each once
  events "$1" "$2" | jq -e '[.events[].version] as $v | $v == [range(1; ($v | length) + 1)]' >/dev/null ||
    fail "run $2: the event versions have a gap"
}
running_with_checkpoint() {  # url id seconds
  for _ in $(seq $(( $3 * 5 ))); do
    if [ "$(status "$1" "$2")" = running ] && [ "$(count "$1" "$2" checkpoint)" -ge 1 ]; then return 0; fi
    sleep 0.2
  done
  fail "run $2 did not reach a checkpoint"
}

# The reference: the local executor.
daemon local "$dir/local.db" --workers 1
S=$(scene 4 31)
ref=$(submit "$URL_local" "$S")
daemon slurm "$dir/slurm.db" --executor slurm --workers 20 --slurm-poll 0.3
wait_status "$URL_local" "$ref" succeeded 120
observables "$URL_local" "$ref" >"$dir/obs-ref"
kill "$PID_local"
lap reference

# identical and kill: the same scene twice through Slurm, the second one's job killed.
a=$(submit "$URL_slurm" "$S")
b=$(submit "$URL_slurm" "$S")
running_with_checkpoint "$URL_slurm" "$b" 60
job_b=$(job_of "$URL_slurm" "$b")
scancel --signal=KILL "$job_b"
wait_status "$URL_slurm" "$a" succeeded 120
wait_status "$URL_slurm" "$b" succeeded 120
same_as_reference "$URL_slurm" "$a"
lap identical
same_as_reference "$URL_slurm" "$b"
gapless "$URL_slurm" "$b"
[ "$(count "$URL_slurm" "$b" job_lost)" = 1 ] || fail "run $b: the killed job is not recorded as job_lost"
[ "$(count "$URL_slurm" "$b" resumed)" = 1 ] || fail "run $b did not resume from its checkpoint"
[ "$(count "$URL_slurm" "$b" job_submitted)" = 2 ] || fail "run $b: not exactly one resubmission"
lap kill

# many: 20 runs at once on the 2-CPU node.
ids=()
for seed in $(seq 101 120); do ids+=("$(submit "$URL_slurm" "$(scene 0.5 "$seed")")"); done
for id in "${ids[@]}"; do wait_status "$URL_slurm" "$id" succeeded 240; done
lap many

# restart: kill -9 the daemon while two jobs run; the workers spool; a new daemon (on another
# worker port) reattaches, ingests and the runs end as if nothing happened.
c1=$(submit "$URL_slurm" "$S")
c2=$(submit "$URL_slurm" "$S")
running_with_checkpoint "$URL_slurm" "$c1" 60
running_with_checkpoint "$URL_slurm" "$c2" 60
kill -9 "$PID_slurm"
sleep 2
daemon slurm "$dir/slurm.db" --executor slurm --workers 20 --slurm-poll 0.3
grep -q "with a Slurm job to reattach to" "$dir/slurm.log" || fail "the restarted daemon did not reattach"
wait_status "$URL_slurm" "$c1" succeeded 120
wait_status "$URL_slurm" "$c2" succeeded 120
cat "$dir"/slurm.db.slurm/"$c1"/job-a1-*.log "$dir"/slurm.db.slurm/"$c2"/job-a1-*.log | grep -q "daemon unreachable; spooling" ||
  fail "no worker spooled while the daemon was down"
for id in "$c1" "$c2"; do
  same_as_reference "$URL_slurm" "$id"
  gapless "$URL_slurm" "$id"
  [ "$(count "$URL_slurm" "$id" job_lost)" = 0 ] || fail "run $id: its job was taken for lost across the restart"
  [ "$(count "$URL_slurm" "$id" job_submitted)" = 1 ] || fail "run $id was submitted twice"
done
lap restart

# cancel: three long runs on two CPUs, so that one job pends in Slurm.
L=$(scene 2000 7)
l1=$(submit "$URL_slurm" "$L"); l2=$(submit "$URL_slurm" "$L"); l3=$(submit "$URL_slurm" "$L")
wait_status "$URL_slurm" "$l1" running 60
wait_status "$URL_slurm" "$l2" running 60
job3=$(job_of "$URL_slurm" "$l3")
[ "$(squeue -h -j "$job3" -o %T)" = PENDING ] || fail "the third job is not pending"
for id in "$l3" "$l1"; do
  job=$(job_of "$URL_slurm" "$id")
  curl -sf -X POST "$URL_slurm/runs/$id/cancel" >/dev/null
  wait_status "$URL_slurm" "$id" cancelled 30
  state=$(squeue -h -t all -j "$job" -o %T)
  [ "$state" = CANCELLED ] || fail "run $id: its job $job is $state after the cancel"
done
curl -sf -X POST "$URL_slurm/runs/$l2/cancel" >/dev/null
wait_status "$URL_slurm" "$l2" cancelled 30
lap cancel
echo "slurm executor: all cases passed"
