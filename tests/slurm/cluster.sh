#!/usr/bin/env bash
# A single-node Slurm cluster for the tests: munged, slurmctld and slurmd as child processes
# of a generated slurm.conf in DIR (root only; proctrack/linuxproc and task/none need no cgroups).
#   tests/slurm/cluster.sh start DIR [PORT]   prints SLURM_CONF=DIR/slurm.conf once the node is idle
#   tests/slurm/cluster.sh stop DIR
set -euo pipefail
cmd=${1:?start|stop}; dir=${2:?folder}; port=${3:-26817}

stop() {
  # Every process started with this folder on its command line (the daemons, and the job
  # steps they leave); a daemon removes its pid file before it has exited.
  local pids
  mapfile -t pids < <(pgrep -f -- "$dir/" || true)
  [ ${#pids[@]} = 0 ] && return 0
  kill "${pids[@]}" 2>/dev/null || true
  for _ in $(seq 100); do
    pgrep -f -- "$dir/" >/dev/null || return 0
    sleep 0.1
  done
  pkill -KILL -f -- "$dir/" || true
  echo "cluster: killed what was still running after 10 s" >&2
}

if [ "$cmd" = stop ]; then stop; exit; fi
[ "$(id -u)" = 0 ] || { echo "cluster: needs root (slurmd runs jobs as their user)" >&2; exit 77; }
# Two suites on one machine (two checkouts) would start clusters on the same ports, and the
# second cluster's node never registers: move on by 100 while either port answers.
listening() { (exec 3<>"/dev/tcp/127.0.0.1/$1") 2>/dev/null; }
for _ in $(seq 50); do
  listening "$port" || listening $((port + 1)) || break
  port=$((port + 100))
done
mkdir -p "$dir"/{munge,spool/ctld,spool/d,log,run}
chmod 700 "$dir/munge"
dd if=/dev/urandom of="$dir/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$dir/munge/munge.key"
host=$(hostname -s)
mem=$(( $(awk '/MemTotal/ {print $2}' /proc/meminfo) / 2048 ))
cat > "$dir/slurm.conf" <<CONF
ClusterName=granulard-test
SlurmctldHost=$host
SlurmctldPort=$port
SlurmdPort=$((port + 1))
AuthType=auth/munge
CryptoType=crypto/munge
AuthInfo=socket=$dir/munge/munge.socket
SlurmUser=root
SlurmdUser=root
StateSaveLocation=$dir/spool/ctld
SlurmdSpoolDir=$dir/spool/d
SlurmctldPidFile=$dir/run/slurmctld.pid
SlurmdPidFile=$dir/run/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
ReturnToService=2
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SlurmctldTimeout=30
SlurmdTimeout=30
InactiveLimit=0
MinJobAge=300
KillWait=5
Waittime=0
NodeName=$host CPUs=$(nproc) RealMemory=$mem State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
munged --socket="$dir/munge/munge.socket" --key-file="$dir/munge/munge.key" \
  --pid-file="$dir/run/munged.pid" --log-file="$dir/log/munged.log" --seed-file="$dir/munge/seed" -f
export SLURM_CONF="$dir/slurm.conf"
slurmctld -f "$SLURM_CONF"
slurmd -f "$SLURM_CONF"
# The node registers within a few seconds on an idle machine; a job can start once it is
# idle. On a loaded 2-core machine (builds beside the suite) registering took over 20 s, so
# the bound is a minute of wall time.
deadline=$(( $(date +%s) + 60 ))
while [ "$(date +%s)" -lt "$deadline" ]; do
  if sinfo -h -o %t 2>/dev/null | grep -qx idle; then echo "SLURM_CONF=$SLURM_CONF"; exit 0; fi
  sleep 0.2
done
echo "cluster: the node did not become idle in 60 s; see $dir/log" >&2
stop
exit 1
