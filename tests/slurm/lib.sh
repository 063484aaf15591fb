# Helpers of the Slurm executor's tests and measurements (sourced): daemons on free ports,
# submit, wait, events, observables. Needs $bin (granulard) and $here (this folder).
# shellcheck shell=bash disable=SC2154  # bin and here are the caller's
# start_cluster PORT: a scratch folder $dir, the test cluster in it, and a trap that kills
# the daemons started (pids) and the cluster and removes the folder.
start_cluster() {
  dir=$(mktemp -d)
  pids=()
  trap cleanup EXIT
  local conf
  conf=$("$here/cluster.sh" start "$dir/cluster" "$1") || exit $?  # 77 (not root): skipped
  export "${conf?}"
}
cleanup() {
  for p in "${pids[@]}"; do kill -9 "$p" 2>/dev/null || true; done
  "$here/cluster.sh" stop "$dir"
  rm -rf "$dir"
}
fail() { echo "FAIL: $*" >&2; exit 1; }
t_start=$(date +%s.%N)
lap() { local now; now=$(date +%s.%N); printf 'case %-9s %6.1f s\n' "$1" "$(echo "$now - $t_start" | bc)"; t_start=$now; }

# daemon NAME DB ARGS...: starts granulard serve, sets URL_<NAME> and PID_<NAME>.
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

