#!/usr/bin/env bash
# Stops what slurm-up.sh started (slurmd, slurmctld, munged), by their pid files. Idempotent.
set -euo pipefail
STATE=${SOFTARM_SLURM_STATE:-/var/lib/softarm-slurm}
for name in slurmd slurmctld munged; do
    pidfile=$STATE/$name.pid
    if [[ -f $pidfile ]] && kill -0 "$(cat "$pidfile")" 2>/dev/null; then
        pid=$(cat "$pidfile")
        kill "$pid"
        for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.2; done
    fi
    rm -f "$pidfile"
done
echo "slurm-down.sh: stopped"
