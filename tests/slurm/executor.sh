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
#   trajectory a run's trajectory frames (/output/trajectory_interval) come back from its job
#              identical to the local executor's
#   live       a running job's frame.json is its live picture (source live, t advancing)
#   drain      a worker that finishes while the daemon is down longer than its drain wait
#              (--slurm-drain-seconds) leaves its records spooled; the restarted daemon ingests
#              them and the run ends succeeded, bit-identical
#   toolarge   a record over --worker-max-body fails the run naming the limit (one job, no
#              loop); the endpoint answers 413 to such a body
#   joboptions a run's own /execution/slurm partition and time limit reach its sbatch line; a
#              partition the cluster does not have fails the run at once with sbatch's reason
# Usage: executor.sh GRANULARD [PORT]; prints each case's wall time.
set -euo pipefail
bin=${1:?granulard binary}; port=${2:-26827}
here=$(cd "$(dirname "$0")" && pwd)

# shellcheck source=tests/slurm/lib.sh
. "$here/lib.sh"
start_cluster "$port"
URL_local='' PID_local='' URL_slurm='' PID_slurm='' URL_small=''  # set by daemon()

# The reference: the local executor.
daemon local "$dir/local.db" --workers 1
# Long enough to be running after its first checkpoint (every 0.3 s) on an idle machine.
S=$(scene 100 31)
ref=$(submit "$URL_local" "$S")
T=$(scene 4 41 | jq -c '.output.trajectory_interval = 0.5')
tref=$(submit "$URL_local" "$T")
slurm_flags=(--executor slurm --workers 20 --slurm-poll 0.3 --slurm-drain-seconds 1)
daemon slurm "$dir/slurm.db" "${slurm_flags[@]}"
wait_status "$URL_local" "$ref" succeeded 120
observables "$URL_local" "$ref" >"$dir/obs-ref"
trajectory() {  # url id: every trajectory frame, without the run id
  local n; n=$(curl -sf "$1/runs/$2/trajectory" | jq .frames)
  [ "$n" -gt 0 ] || fail "run $2 has no trajectory frames"
  for k in $(seq 0 $(( n - 1 ))); do curl -sf "$1/runs/$2/trajectory/frames/$k" | jq -c 'del(.run_id)'; done
}
wait_status "$URL_local" "$tref" succeeded 120
trajectory "$URL_local" "$tref" >"$dir/traj-ref"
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

# trajectory: the same recorded run through Slurm.
t=$(submit "$URL_slurm" "$T")
wait_status "$URL_slurm" "$t" succeeded 120
trajectory "$URL_slurm" "$t" >"$dir/traj-$t"
cmp -s "$dir/traj-ref" "$dir/traj-$t" || fail "run $t: trajectory frames differ from the local executor's"
echo "trajectory: $(wc -l <"$dir/traj-ref") frames identical"
lap trajectory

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
daemon slurm "$dir/slurm.db" "${slurm_flags[@]}"
grep -q "with a Slurm job to reattach to" "$dir/slurm.log" || fail "the restarted daemon did not reattach"
wait_status "$URL_slurm" "$c1" succeeded 120
wait_status "$URL_slurm" "$c2" succeeded 120
# (grep reads the files itself: `cat | grep -q` fails under pipefail when grep stops early)
grep -q "daemon unreachable; spooling" "$dir"/slurm.db.slurm/"$c1"/job-a1-*.log "$dir"/slurm.db.slurm/"$c2"/job-a1-*.log ||
  fail "no worker spooled while the daemon was down"
for id in "$c1" "$c2"; do
  same_as_reference "$URL_slurm" "$id"
  gapless "$URL_slurm" "$id"
  [ "$(count "$URL_slurm" "$id" job_lost)" = 0 ] || fail "run $id: its job was taken for lost across the restart"
  [ "$(count "$URL_slurm" "$id" job_submitted)" = 1 ] || fail "run $id was submitted twice"
done
lap restart

# drain: the daemon stays down until the job has ended and its worker has given up waiting.
d=$(submit "$URL_slurm" "$S")
running_with_checkpoint "$URL_slurm" "$d" 60
job_d=$(job_of "$URL_slurm" "$d")
kill -9 "$PID_slurm"
for _ in $(seq 600); do
  [ "$(squeue -h -t all -j "$job_d" -o %T)" = COMPLETED ] && break
  sleep 0.2
done
[ "$(squeue -h -t all -j "$job_d" -o %T)" = COMPLETED ] || fail "job $job_d did not end while the daemon was down"
grep -q "left spooled for the daemon" "$dir"/slurm.db.slurm/"$d"/job-a1-*.log || fail "run $d: its worker did not leave its records spooled"
daemon slurm "$dir/slurm.db" "${slurm_flags[@]}"
wait_status "$URL_slurm" "$d" succeeded 60
grep -q "run $d: ingested" "$dir/slurm.log" || fail "run $d: the restarted daemon did not ingest its spool"
same_as_reference "$URL_slurm" "$d"
gapless "$URL_slurm" "$d"
[ "$(count "$URL_slurm" "$d" job_submitted)" = 1 ] || fail "run $d was resubmitted"
lap drain

# cancel: three long runs on two CPUs, so that one job pends in Slurm.
L=$(scene 2000 7)
l1=$(submit "$URL_slurm" "$L"); l2=$(submit "$URL_slurm" "$L"); l3=$(submit "$URL_slurm" "$L")
wait_status "$URL_slurm" "$l1" running 60
wait_status "$URL_slurm" "$l2" running 60
job3=$(job_of "$URL_slurm" "$l3")
[ "$(squeue -h -j "$job3" -o %T)" = PENDING ] || fail "the third job is not pending"
lap cancel-setup
# live: a running job's picture is live and moves on (local runs publish at the sampling interval).
f1=$(curl -sf "$URL_slurm/runs/$l1/frame.json" | jq -c '{source, t}')
sleep 1.5
f2=$(curl -sf "$URL_slurm/runs/$l1/frame.json" | jq -c '{source, t}')
jq -e --argjson a "$f1" --argjson b "$f2" '$a.source == "live" and $b.source == "live" and $b.t > $a.t' <<<null >/dev/null ||
  fail "run $l1: frame.json $f1 then $f2, wanted live pictures with t advancing"
lap live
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

# toolarge: a daemon whose worker endpoint takes 4 KB bodies; a checkpoint is larger.
daemon small "$dir/small.db" --executor slurm --workers 2 --slurm-poll 0.3 --worker-max-body 4096
big=$(submit "$URL_small" "$(scene 0.5 301)")
wait_status "$URL_small" "$big" failed 60
reason=$(curl -sf "$URL_small/runs/$big" | jq -r .failure_reason)
[[ "$reason" == *"--worker-max-body"* ]] || fail "run $big: reason '$reason' does not name the limit"
[ "$(count "$URL_small" "$big" job_submitted)" = 1 ] || fail "run $big: more than one job"
head -c 5000 /dev/zero >"$dir/5k"
got=$(curl -s -o /dev/null -w '%{http_code}' -X POST "$(cat "$dir/small.db.slurm/daemon-url")/worker/v1/runs/$big/checkpoint?k=0&step=1&sim_time=1" \
  -H "Authorization: Bearer $(cat "$dir/small.db.slurm/$big/token-a1")" -H "X-Granulard-Attempt: 1" --data-binary @"$dir/5k")
[ "$got" = 413 ] || fail "a 5000-byte body to a 4096-byte endpoint: $got, wanted 413"
lap toolarge

own=$(scene 0.5 201 | jq -c '. + {execution: {slurm: {partition: "debug", time_limit_minutes: 7}}}')
j=$(submit "$URL_slurm" "$own")
nosuch=$(submit "$URL_slurm" "$(jq -c '.execution.slurm.partition = "nosuch"' <<<"$own")")
wait_status "$URL_slurm" "$nosuch" failed 30
reason=$(curl -sf "$URL_slurm/runs/$nosuch" | jq -r .failure_reason)
[[ "$reason" == *"sbatch failed"*"artition"* ]] || fail "run $nosuch on a partition that does not exist: reason '$reason'"
[ "$(count "$URL_slurm" "$nosuch" job_submitted)" = 0 ] || fail "run $nosuch has a job"
wait_status "$URL_slurm" "$j" succeeded 120
job=$(job_of "$URL_slurm" "$j")
line=$(squeue -h -t all -j "$job" -o '%P %l')
[ "$line" = "debug 7:00" ] || fail "run $j: its job $job has partition and time limit '$line', wanted 'debug 7:00'"
events "$URL_slurm" "$j" | jq -e '[.events[] | select(.type == "job_submitted")][0].payload |
  .partition == "debug" and .time_limit_minutes == 7' >/dev/null || fail "run $j: job_submitted does not record its options"
lap joboptions
echo "slurm executor: all cases passed"
