#!/usr/bin/env bash
# A SLURM cluster of several hosts on one machine, for the fault test (Debian's slurm-wlm,
# 22.05), without containers: each host is a network namespace with an address of its own
# that exists only inside the namespaces, and a hostname of its own (a UTS namespace), on
# one shared folder.
#
#   scripts/slurm-netns-cluster.sh start DIR NODES   # slurmctld + NODES slurmd (1-8)
#   scripts/slurm-netns-cluster.sh ctl DIR CMD...    # CMD where the controller is (sbatch,
#                                                    # squeue, scontrol: SLURM_CONF set)
#   scripts/slurm-netns-cluster.sh lose DIR K        # node K is lost: every process in
#                                                    # its namespace killed (slurmd, its
#                                                    # jobs) and its link cut
#   scripts/slurm-netns-cluster.sh stop DIR          # every process killed, every
#                                                    # namespace and link removed
#
# Needs root (ip netns, unshare). The namespaces are isolate-<tag>-ctl and
# isolate-<tag>-n1..nN, <tag> drawn from DIR's path; the controller's namespace holds a
# bridge, each node a veth pair into it; addresses 10.213.<tag>.1 (the controller) and
# 10.213.<tag>.(10+K), with no route to anything else. AuthType=auth/none, as in
# slurm-cluster.sh: a cluster for tests, never one to expose (it is reachable only from
# inside its namespaces). DIR's path may hold only letters, digits and . _ / + -.
set -euo pipefail

cmd=${1:?usage: slurm-netns-cluster.sh start|ctl|lose|stop DIR ...}
dir=${2:?usage: slurm-netns-cluster.sh start|ctl|lose|stop DIR ...}
safe='^[A-Za-z0-9._/+-]+$'
refuse() {
  echo "slurm-netns-cluster.sh: $1" >&2
  exit 2
}
[[ $dir =~ $safe ]] || refuse "$dir: slurm.conf cannot hold this path; give one of letters, digits and . _ / + -"
mkdir -p "$dir"
dir=$(cd "$dir" && pwd)
[[ $dir =~ $safe ]] || refuse "$dir: slurm.conf cannot hold this path; give one of letters, digits and . _ / + -"
export PATH="$PATH:/usr/sbin:/sbin"
# One tag per folder (so that two clusters on one machine do not meet): 1-250.
tag=$(($(printf '%s' "$dir" | cksum | cut -d' ' -f1) % 250 + 1))
ns_ctl="isolate-$tag-ctl"
net="10.213.$tag"

nodes_of() {
  if [ -f "$dir/nodes" ]; then cat "$dir/nodes"; else echo 0; fi
}

stop() {
  local n
  n=$(nodes_of)
  for ns in "$ns_ctl" $(for k in $(seq 1 "$n"); do echo "isolate-$tag-n$k"; done); do
    if ip netns list 2>/dev/null | grep -q "^$ns\b"; then
      for pid in $(ip netns pids "$ns" 2>/dev/null); do kill -9 "$pid" 2>/dev/null || true; done
      ip netns del "$ns" 2>/dev/null || true
    fi
  done
  rm -f "$dir/nodes"
}

case "$cmd" in
  stop)
    stop
    exit 0
    ;;
  ctl)
    shift 2
    exec nsenter --net="/run/netns/$ns_ctl" env SLURM_CONF="$dir/slurm.conf" "$@"
    ;;
  lose)
    k=${3:?usage: slurm-netns-cluster.sh lose DIR K}
    [[ $k =~ ^[1-8]$ ]] || refuse "K=$k: a node number, 1 to 8"
    ns="isolate-$tag-n$k"
    for pid in $(ip netns pids "$ns"); do kill -9 "$pid" 2>/dev/null || true; done
    ip -n "$ns" link set "veth$k" down
    exit 0
    ;;
  start) ;;
  *) refuse "unknown command $cmd (start, ctl, lose or stop)" ;;
esac

nodes=${3:?usage: slurm-netns-cluster.sh start DIR NODES}
[[ $nodes =~ ^[1-8]$ ]] || refuse "NODES=$nodes: 1 to 8"
for tool in ip unshare nsenter slurmctld slurmd sbatch sinfo; do
  command -v "$tool" >/dev/null 2>&1 || refuse "$tool not found (apt-get install iproute2 util-linux slurm-wlm)"
done
[ "$(id -u)" = 0 ] || refuse "network namespaces need root"
stop

# The network: a bridge in the controller's namespace, a veth pair into it for each node.
ip netns add "$ns_ctl"
echo "$nodes" >"$dir/nodes"
ip -n "$ns_ctl" link set lo up
ip -n "$ns_ctl" link add br0 type bridge
ip -n "$ns_ctl" addr add "$net.1/24" dev br0
ip -n "$ns_ctl" link set br0 up
for k in $(seq 1 "$nodes"); do
  ns="isolate-$tag-n$k"
  ip netns add "$ns"
  ip -n "$ns" link set lo up
  ip -n "$ns" link add "veth$k" type veth peer name "port$k" netns "$ns_ctl"
  ip -n "$ns_ctl" link set "port$k" master br0 up
  ip -n "$ns" addr add "$net.$((10 + k))/24" dev "veth$k"
  ip -n "$ns" link set "veth$k" up
done

cpus=$(nproc)
memory_mb=$(($(awk '/^MemTotal:/ { print int($2 / 1024) }' /proc/meminfo) / nodes))
user=$(id -un)
mkdir -p "$dir/state" "$dir/spool" "$dir/log"
{
  cat <<EOF
ClusterName=isolate-netns
SlurmctldHost=ctl($net.1)
SlurmUser=$user
SlurmdUser=$user
AuthType=auth/none
CredType=cred/none
# A requeued job may start again after cred_expire (default 120 s).
AuthInfo=cred_expire=10
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
MpiDefault=none
ReturnToService=2
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool/%n
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd-%n.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd-%n.log
SlurmctldPort=6817
SlurmdPort=6818
SlurmdTimeout=10
SlurmctldTimeout=10
MessageTimeout=5
InactiveLimit=0
KillWait=2
JobRequeue=1
JobCompType=jobcomp/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MinJobAge=600
EOF
  for k in $(seq 1 "$nodes"); do
    echo "NodeName=node$k NodeAddr=$net.$((10 + k)) NodeHostname=node$k CPUs=$cpus RealMemory=$memory_mb State=UNKNOWN"
  done
  echo "PartitionName=debug Nodes=node[1-$nodes] Default=YES MaxTime=INFINITE State=UP OverSubscribe=YES"
} >"$dir/slurm.conf"

# Each daemon enters its network namespace only (nsenter: `ip netns exec` would also mount
# a fresh /sys, without the cgroup folders slurmd reads) and takes a hostname of its own
# (a UTS namespace), which tells it which host of slurm.conf it is.
in_ns() {
  nsenter --net="/run/netns/$1" unshare --uts sh -c "hostname $2 && exec $3 -f '$dir/slurm.conf' $4"
}
in_ns "$ns_ctl" ctl slurmctld -c
for k in $(seq 1 "$nodes"); do
  mkdir -p "$dir/spool/node$k"
  in_ns "isolate-$tag-n$k" "node$k" slurmd ""
done
for _ in $(seq 150); do
  up=$(nsenter --net="/run/netns/$ns_ctl" env SLURM_CONF="$dir/slurm.conf" sinfo -h -N -o '%T' 2>/dev/null | grep -cE '^(idle|mixed|allocated)' || true)
  if [ "$up" = "$nodes" ]; then
    echo "slurm cluster of $nodes nodes up: $dir (namespaces isolate-$tag-*)"
    exit 0
  fi
  sleep 0.2
done
echo "slurm-netns-cluster.sh: the cluster did not come up in 30 s; logs in $dir/log" >&2
nsenter --net="/run/netns/$ns_ctl" env SLURM_CONF="$dir/slurm.conf" sinfo -N >&2 || true
tail -n 20 "$dir"/log/*.log >&2 || true
stop
exit 1
