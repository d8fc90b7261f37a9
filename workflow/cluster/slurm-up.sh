#!/usr/bin/env bash
# A one-node Slurm on this machine (localhost), for tests and for trying the SLURM profile:
# installs Debian's slurm-wlm and munge when missing, writes a slurm.conf sized to the machine
# (no accounting daemon: job state comes from squeue), starts munged, slurmctld and slurmd, and
# waits until sinfo shows the node idle. Idempotent; run as root. Undo with slurm-down.sh.
set -euo pipefail

STATE=${SOFTARM_SLURM_STATE:-/var/lib/softarm-slurm}
CONF=/etc/slurm/slurm.conf
MARK="# written by softarm workflow/cluster/slurm-up.sh"

[[ $(id -u) == 0 ]] || { echo "slurm-up.sh: run as root (it installs packages and starts daemons)" >&2; exit 1; }

if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -q >/dev/null
    apt-get install -y -q slurm-wlm munge >/dev/null
fi

if [[ -f $CONF ]] && ! grep -qF "$MARK" "$CONF"; then
    echo "slurm-up.sh: $CONF exists and was not written by this script; leaving this Slurm alone" >&2
    exit 1
fi

mkdir -p "$STATE"/{ctld,d,log} /etc/slurm /run/munge
[[ -s /etc/munge/munge.key ]] || { mkdir -p /etc/munge; dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none; }
chmod 0400 /etc/munge/munge.key

if ! munge -n </dev/null >/dev/null 2>&1; then
    # --force: runs as root, where Debian's service would run it as the munge user.
    munged --force --pid-file "$STATE/munged.pid" --log-file "$STATE/log/munged.log" --seed-file "$STATE/munged.seed" \
        </dev/null >/dev/null 2>&1
    for _ in $(seq 50); do munge -n </dev/null >/dev/null 2>&1 && break; sleep 0.2; done
fi

HOST=$(hostname -s)
# What slurmd detects itself (CPUs, sockets, cores, memory), so the node is never drained as
# smaller than configured; a little memory is left to the system.
NODE=$(slurmd -C | head -1)
CPUS=$(grep -o 'CPUs=[0-9]*' <<<"$NODE" | cut -d= -f2)
MEM=$(grep -o 'RealMemory=[0-9]*' <<<"$NODE" | cut -d= -f2)
MEM=$(( MEM * 95 / 100 ))
NEW=$(cat <<CONF
$MARK
ClusterName=softarm
SlurmctldHost=$HOST(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
SchedulerType=sched/backfill
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
MpiDefault=none
ReturnToService=2
StateSaveLocation=$STATE/ctld
SlurmdSpoolDir=$STATE/d
SlurmctldPidFile=$STATE/slurmctld.pid
SlurmdPidFile=$STATE/slurmd.pid
SlurmctldLogFile=$STATE/log/slurmctld.log
SlurmdLogFile=$STATE/log/slurmd.log
SlurmctldDebug=info
# Kept after completion for a while, so squeue (no accounting) still shows how a job ended.
MinJobAge=600
NodeName=$HOST NodeAddr=127.0.0.1 CPUs=$CPUS RealMemory=$MEM State=UNKNOWN
PartitionName=main Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF
)
if [[ ! -f $CONF ]] || [[ $(cat "$CONF") != "$NEW" ]]; then
    printf '%s\n' "$NEW" >"$CONF"
    if [[ -f $STATE/slurmctld.pid ]] && kill -0 "$(cat "$STATE/slurmctld.pid")" 2>/dev/null; then
        scontrol reconfigure
    fi
fi

running() { [[ -f $1 ]] && kill -0 "$(cat "$1")" 2>/dev/null; }
# Daemons get no terminal or pipe of ours (a caller reading our output would wait for them); they log to $STATE/log.
running "$STATE/slurmctld.pid" || slurmctld </dev/null >/dev/null 2>&1
running "$STATE/slurmd.pid" || slurmd </dev/null >/dev/null 2>&1

for _ in $(seq 120); do
    state=$(sinfo -h -N -n "$HOST" -o %T 2>/dev/null || true)
    case $state in
        idle|mixed|allocated) echo "slurm-up.sh: node $HOST $state ($CPUS CPUs, ${MEM} MB)"; exit 0 ;;
        down*|drain*) scontrol update NodeName="$HOST" State=RESUME 2>/dev/null || true ;;
    esac
    sleep 0.5
done
echo "slurm-up.sh: node $HOST not idle after 60 s (state '${state:-none}'); see $STATE/log/" >&2
exit 1
