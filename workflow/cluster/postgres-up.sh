#!/usr/bin/env bash
# A PostgreSQL on 127.0.0.1 for MLflow's backend store: installs Debian's postgresql when
# missing, creates and starts the cluster "softarm" (port $SOFTARM_PG_PORT, default 5433), a
# role softarm (password softarm: it listens on 127.0.0.1 only) and the database named by $1
# (default mlflow). Idempotent; run as root. Undo with postgres-down.sh.
set -euo pipefail
DB=${1:-mlflow}
PORT=${SOFTARM_PG_PORT:-5433}
[[ $(id -u) == 0 ]] || { echo "postgres-up.sh: run as root (it installs packages and starts PostgreSQL)" >&2; exit 1; }
[[ $DB =~ ^[a-z_][a-z0-9_]*$ ]] || { echo "postgres-up.sh: database name '$DB' must match [a-z_][a-z0-9_]*" >&2; exit 1; }

if ! command -v pg_createcluster >/dev/null; then
    DEBIAN_FRONTEND=noninteractive apt-get update -q >/dev/null
    DEBIAN_FRONTEND=noninteractive apt-get install -y -q postgresql >/dev/null
fi
VERSION=$(ls /usr/lib/postgresql | sort -n | tail -1)
if ! pg_lsclusters -h | awk '{print $1, $2}' | grep -qx "$VERSION softarm"; then
    pg_createcluster -p "$PORT" "$VERSION" softarm -- --auth-local=peer --auth-host=scram-sha-256 >/dev/null
fi
pg_lsclusters -h | awk -v v="$VERSION" '$1 == v && $2 == "softarm" {print $4}' | grep -qx online \
    || pg_ctlcluster "$VERSION" softarm start </dev/null >/dev/null 2>&1 \
    || { echo "postgres-up.sh: PostgreSQL did not start; see /var/log/postgresql/" >&2; exit 1; }
psql_() { su postgres -c "psql -p $PORT -v ON_ERROR_STOP=1 -qtAc \"$1\""; }
for _ in $(seq 60); do psql_ "SELECT 1" >/dev/null 2>&1 && break; sleep 0.5; done
[[ $(psql_ "SELECT 1 FROM pg_roles WHERE rolname = 'softarm'") == 1 ]] \
    || psql_ "CREATE ROLE softarm LOGIN PASSWORD 'softarm'"
[[ $(psql_ "SELECT 1 FROM pg_database WHERE datname = '$DB'") == 1 ]] \
    || psql_ "CREATE DATABASE $DB OWNER softarm"
echo "postgresql://softarm:softarm@127.0.0.1:$PORT/$DB"
