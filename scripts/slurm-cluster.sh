#!/usr/bin/env bash
# A single-node SLURM cluster in a folder, for the tests (Debian's slurm-wlm, 22.05):
#
#   scripts/slurm-cluster.sh start DIR    # writes DIR/slurm.conf, starts slurmctld and slurmd
#   export SLURM_CONF=DIR/slurm.conf      # then sbatch, squeue, scancel talk to it
#   scripts/slurm-cluster.sh stop DIR     # stops both, by the process ids in DIR
#
# No munge, no systemd, no root needed beyond what runs the daemons: AuthType=auth/none,
# CredType=cred/none, ProctrackType=proctrack/linuxproc, TaskPlugin=task/none; one node
# (this host) with this machine's CPUs; state, spool, logs and pid files under DIR. With
# auth/none anyone who reaches the daemons can run jobs as the user running them, so they
# listen on 127.0.0.1 only (CommunicationParameters=NoCtldInAddrAny,NoInAddrAny): a test
# cluster for this machine, never one to expose. DIR's path may hold only letters, digits
# and . _ / + - (slurm.conf has no quoting).
set -euo pipefail

cmd=${1:?usage: slurm-cluster.sh start|stop DIR}
dir=${2:?usage: slurm-cluster.sh start|stop DIR}
# slurm.conf cannot quote: a path with a space, '#', '=' or a quote breaks its lines.
safe='^[A-Za-z0-9._/+-]+$'
if ! [[ $dir =~ $safe ]]; then
  echo "slurm-cluster.sh: $dir: slurm.conf cannot hold this path; give a folder whose path has only letters, digits and . _ / + -" >&2
  exit 2
fi
mkdir -p "$dir"
dir=$(cd "$dir" && pwd)
if ! [[ $dir =~ $safe ]]; then
  echo "slurm-cluster.sh: $dir: slurm.conf cannot hold this path; give a folder whose path has only letters, digits and . _ / + -" >&2
  exit 2
fi

stop() {
  for d in slurmd slurmctld; do
    if [ -f "$dir/$d.pid" ]; then
      pid=$(cat "$dir/$d.pid")
      kill "$pid" 2>/dev/null || true
      for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
      kill -9 "$pid" 2>/dev/null || true
      rm -f "$dir/$d.pid"
    fi
  done
}

case "$cmd" in
  stop)
    stop
    exit 0
    ;;
  start) ;;
  *)
    echo "slurm-cluster.sh: unknown command $cmd (start or stop)" >&2
    exit 2
    ;;
esac

for tool in slurmctld slurmd sbatch sinfo; do
  if ! command -v "$tool" >/dev/null 2>&1 && ! [ -x "/usr/sbin/$tool" ]; then
    echo "slurm-cluster.sh: $tool not found (apt-get install slurm-wlm)" >&2
    exit 2
  fi
done
export PATH="$PATH:/usr/sbin"

host=$(hostname -s)
cpus=$(nproc)
memory_mb=$(awk '/^MemTotal:/ { print int($2 / 1024) }' /proc/meminfo)
user=$(id -un)
mkdir -p "$dir/state" "$dir/spool" "$dir/log"
cat >"$dir/slurm.conf" <<EOF
ClusterName=isolate-test
SlurmctldHost=$host(127.0.0.1)
SlurmUser=$user
SlurmdUser=$user
AuthType=auth/none
CredType=cred/none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
MpiDefault=none
CommunicationParameters=NoCtldInAddrAny,NoInAddrAny
ReturnToService=2
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
SlurmctldPort=$((16817 + RANDOM % 1000))
SlurmdPort=$((17817 + RANDOM % 1000))
JobCompType=jobcomp/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MinJobAge=600
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$memory_mb State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP OverSubscribe=YES
EOF
export SLURM_CONF="$dir/slurm.conf"
stop
slurmctld -c -f "$SLURM_CONF"
slurmd -f "$SLURM_CONF"
for _ in $(seq 100); do
  if sinfo -h -o '%T' 2>/dev/null | grep -qE '^(idle|mixed|allocated)'; then
    echo "slurm cluster up: SLURM_CONF=$SLURM_CONF ($host, $cpus CPUs)"
    exit 0
  fi
  sleep 0.2
done
echo "slurm-cluster.sh: the cluster did not come up in 20 s; logs in $dir/log" >&2
sinfo >&2 || true
tail -n 20 "$dir/log/slurmctld.log" "$dir/log/slurmd.log" >&2 || true
stop
exit 1
