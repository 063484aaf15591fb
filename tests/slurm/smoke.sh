#!/usr/bin/env bash
# The test cluster works here: a batch job runs and completes, and scancel ends a running one
# with the state CANCELLED. (The Slurm executor of issue 16 is built on this.)
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
dir=$(mktemp -d)
trap '"$here/cluster.sh" stop "$dir"; rm -rf "$dir"' EXIT
conf=$("$here/cluster.sh" start "$dir" "${1:-26817}") || exit $?  # 77 (not root): skipped
export "${conf?}"

state() { scontrol show job "$1" | sed -n 's/.*JobState=\([A-Z_]*\).*/\1/p'; }
wait_state() {  # job, wanted state, seconds
  for _ in $(seq $(( $3 * 5 ))); do [ "$(state "$1")" = "$2" ] && return 0; sleep 0.2; done
  echo "job $1: state $(state "$1"), wanted $2" >&2; return 1
}

# shellcheck disable=SC2016  # expanded by the job's shell, not here
done_job=$(sbatch --parsable -o "$dir/done-%j.out" --wrap 'echo "job $SLURM_JOB_ID ran"')
wait_state "$done_job" COMPLETED 30
grep -qx "job $done_job ran" "$dir/done-$done_job.out"

long_job=$(sbatch --parsable -o /dev/null --wrap 'sleep 60')
wait_state "$long_job" RUNNING 30
scancel "$long_job"
wait_state "$long_job" CANCELLED 15
echo "slurm smoke: jobs $done_job (completed) and $long_job (cancelled)"
