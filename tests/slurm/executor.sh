#!/usr/bin/env bash
# granulard serve --executor slurm on the test cluster (cluster.sh), against the local executor:
#   identical  a run through Slurm has observables bit-identical to the same run run locally
#   kill       a job killed mid-run (scancel --signal=KILL) is recorded as job_lost, resubmitted,
#              resumes from its checkpoint and still ends bit-identical
#   many       20 runs submitted at once queue on the node and all complete
#   restart    a daemon killed with kill -9 while jobs run is restarted, reattaches to them
#              (no job_lost, no second job) and their runs end bit-identical, events gapless
#   badinput   the worker endpoint answers 4xx to bad tokens, attempts, records and bodies
#   cancel     cancel of a job still pending in Slurm and of a running one
# Usage: executor.sh GRANULARD [PORT]; prints each case's wall time.
set -euo pipefail
bin=${1:?granulard binary}; port=${2:-26827}
here=$(cd "$(dirname "$0")" && pwd)

# shellcheck source=tests/slurm/lib.sh
. "$here/lib.sh"
start_cluster "$port"
URL_local='' PID_local='' URL_slurm='' PID_slurm=''  # set by daemon()

# The reference: the local executor.
daemon local "$dir/local.db" --workers 1
# Long enough to be running after its first checkpoint (every 0.3 s) on an idle machine.
S=$(scene 100 31)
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
lap cancel-setup
# badinput: the worker endpoint answers 4xx to every bad request (the pending run's worker has
# not started, so its record count stays 0) and the daemon still serves.
spool="$dir/slurm.db.slurm"; wurl=$(cat "$spool/daemon-url"); tok=$(cat "$spool/$l3/token-a1")
expect() {  # code, what, curl args...
  local want=$1 what=$2 got; shift 2
  got=$(curl -s -o /dev/null -w '%{http_code}' "$@")
  [ "$got" = "$want" ] || fail "worker endpoint, $what: $got, wanted $want"
}
w="$wurl/worker/v1/runs/$l3"; auth=(-H "Authorization: Bearer $tok" -H "X-Granulard-Attempt: 1")
expect 401 "wrong token" -X POST "$w/events?k=0" -H "Authorization: Bearer nope" -H "X-Granulard-Attempt: 1" -d '{}'
expect 401 "no token" "$w/start"
expect 409 "old attempt" "$w/start" -H "Authorization: Bearer $tok" -H "X-Granulard-Attempt: 0"
expect 404 "unknown run" "$wurl/worker/v1/runs/r0000000000000000/start" "${auth[@]}"
expect 404 "no such route" "$wurl/worker/v1/runs/$l3/nothing" "${auth[@]}"
records=$(curl -sf "$w/start" "${auth[@]}" | jq .records)
[ "$records" = 0 ] || fail "the pending run has $records worker records"
expect 400 "no k" -X POST "$w/events" "${auth[@]}" -d '{"type":"progress","payload":{}}'
expect 409 "a gap in k" -X POST "$w/events?k=5" "${auth[@]}" -d '{"type":"progress","payload":{}}'
expect 400 "not JSON" -X POST "$w/events?k=0" "${auth[@]}" -d '{"type":'
expect 400 "payload not an object" -X POST "$w/events?k=0" "${auth[@]}" -d '{"type":"progress","payload":[1]}'
expect 422 "a daemon's event type" -X POST "$w/events?k=0" "${auth[@]}" -d '{"type":"submitted","payload":{}}'
expect 409 "progress while queued" -X POST "$w/events?k=0" "${auth[@]}" -d '{"type":"progress","payload":{}}'
expect 400 "bad sample" -X POST "$w/samples?k=0" "${auth[@]}" -d '{"samples":[["theta","x",1]]}'
expect 400 "checkpoint without step" -X POST "$w/checkpoint?k=0&sim_time=1" "${auth[@]}" --data-binary x
expect 400 "checkpoint at NaN" -X POST "$w/checkpoint?k=0&step=1&sim_time=nan" "${auth[@]}" --data-binary x
expect 400 "bad frame" -X POST "$w/frames" "${auth[@]}" -d '{"frames":[{"step":1,"t":0,"x":[1],"y":[]}]}'
expect 400 "bad back" "$w/checkpoint?back=-1" "${auth[@]}"
expect 404 "no checkpoint" "$w/checkpoint?back=0" "${auth[@]}"
[ "$(status "$URL_slurm" "$l3")" = queued ] || fail "bad worker requests changed the run"
lap badinput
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
