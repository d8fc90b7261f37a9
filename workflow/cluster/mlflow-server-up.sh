#!/usr/bin/env bash
# An MLflow tracking server on http://127.0.0.1:PORT whose backend store is PostgreSQL
# (postgres-up.sh DB) and whose artifacts are files under $SOFTARM_MLFLOW_STATE; waits until it
# answers. Usage: mlflow-server-up.sh PORT [DB]. Idempotent; run as root, with the softarm
# environment's `mlflow` on PATH. Undo with mlflow-server-down.sh PORT.
set -euo pipefail
PORT=${1:?usage: mlflow-server-up.sh PORT [DB]}
DB=${2:-mlflow}
HERE=$(cd "$(dirname "$0")" && pwd)
STATE=${SOFTARM_MLFLOW_STATE:-/var/lib/softarm-mlflow}/$PORT
URL=http://127.0.0.1:$PORT
answers() { python3 -c "import urllib.request,sys; urllib.request.urlopen(sys.argv[1], timeout=2)" "$URL/health" 2>/dev/null; }

if answers; then echo "$URL"; exit 0; fi
BACKEND=$("$HERE/postgres-up.sh" "$DB")
mkdir -p "$STATE/artifacts"
# setsid: the server outlives this script and the shell that ran it.
setsid nohup mlflow server --backend-store-uri "$BACKEND" --artifacts-destination "$STATE/artifacts" \
    --host 127.0.0.1 --port "$PORT" --workers 1 >"$STATE/server.log" 2>&1 </dev/null &
echo $! >"$STATE/server.pid"
for _ in $(seq 240); do
    if answers; then echo "$URL"; exit 0; fi
    kill -0 "$(cat "$STATE/server.pid")" 2>/dev/null || break
    sleep 0.5
done
echo "mlflow-server-up.sh: no answer from $URL; see $STATE/server.log:" >&2
tail -5 "$STATE/server.log" >&2
exit 1
