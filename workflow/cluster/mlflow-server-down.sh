#!/usr/bin/env bash
# Stops the MLflow server that mlflow-server-up.sh PORT started (its process group). Idempotent.
set -euo pipefail
PORT=${1:?usage: mlflow-server-down.sh PORT}
PIDFILE=${SOFTARM_MLFLOW_STATE:-/var/lib/softarm-mlflow}/$PORT/server.pid
if [[ -f $PIDFILE ]] && kill -0 "$(cat "$PIDFILE")" 2>/dev/null; then
    pid=$(cat "$PIDFILE")
    kill -- "-$pid" 2>/dev/null || kill "$pid"   # the server and its workers
    for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.2; done
fi
rm -f "$PIDFILE"
echo "mlflow-server-down.sh: stopped"
