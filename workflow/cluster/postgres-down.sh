#!/usr/bin/env bash
# Stops the cluster "softarm" that postgres-up.sh started; with --drop DB, drops that database first.
set -euo pipefail
PORT=${SOFTARM_PG_PORT:-5433}
command -v pg_lsclusters >/dev/null || exit 0
VERSION=$(ls /usr/lib/postgresql | sort -n | tail -1)
state=$(pg_lsclusters -h | awk -v v="$VERSION" '$1 == v && $2 == "softarm" {print $4}')
if [[ ${1:-} == --drop && -n ${2:-} && $state == online ]]; then
    su postgres -c "psql -p $PORT -qc 'DROP DATABASE IF EXISTS $2 WITH (FORCE)'"
fi
[[ $state == online ]] && pg_ctlcluster "$VERSION" softarm stop
echo "postgres-down.sh: stopped"
