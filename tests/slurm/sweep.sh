#!/usr/bin/env bash
# Measurement (not a ctest): clients/sweep of N runs (default 20; the drum of executor.sh,
# seeds 1..N, SIM_TIME of rotation) against `--executor local --workers 2` and against
# `--executor slurm --workers N` on the test cluster, from the first submit to the last run's
# end; the two CSVs of theta_mean_deg must agree. Prints one JSON line. Usage: sweep.sh GRANULARD [N] [SIM_TIME] [PORT]
set -euo pipefail
bin=${1:?granulard binary}; n=${2:-20}; sim_time=${3:-0.5}; port=${4:-26837}
here=$(cd "$(dirname "$0")" && pwd)
# shellcheck source=tests/slurm/lib.sh
. "$here/lib.sh"
start_cluster "$port"
URL_local='' URL_slurm=''  # set by daemon()

sweep() {  # url -> wall seconds of clients/sweep over the seeds (it submits, waits, collects)
  local t0
  t0=$(date +%s.%N)
  scene "$sim_time" 1 | GRANULARD_URL=$1 "$here/../../clients/sweep" - --param seed --values "$(seq -s, 1 "$n")" \
    --summary theta_mean_deg -o "$dir/sweep-$2.csv" >&2 || fail "the sweep through $2 did not succeed"
  echo "$(date +%s.%N) - $t0" | bc
}
daemon local "$dir/local.db" --workers 2 --checkpoint-seconds 30
local_s=$(sweep "$URL_local" local)

daemon slurm "$dir/slurm.db" --executor slurm --workers "$n" --checkpoint-seconds 30
slurm_s=$(sweep "$URL_slurm" slurm)
cmp -s <(cut -d, -f1,2 "$dir/sweep-local.csv") <(cut -d, -f1,2 "$dir/sweep-slurm.csv") ||
  fail "the two sweeps' summaries differ"
mean_run() {  # url name -> mean of the runs' own wall_seconds (progress), the compute part
  tail -n +2 "$dir/sweep-$2.csv" | cut -d, -f3 | while read -r id; do curl -sf "$1/runs/$id" | jq .progress.wall_seconds; done |
    jq -s 'add / length'
}
local_run=$(mean_run "$URL_local" local); slurm_run=$(mean_run "$URL_slurm" slurm)
printf '{"runs": %s, "sim_time": %s, "cpus": %s, "local_workers_2_seconds": %.1f, "slurm_seconds": %.1f, "run_wall_seconds_mean": {"local": %.2f, "slurm": %.2f}}\n' \
  "$n" "$sim_time" "$(nproc)" "$local_s" "$slurm_s" "$local_run" "$slurm_run"
