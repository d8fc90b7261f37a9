#!/usr/bin/env bash
# How this folder was made (it predates the workflow's studies, and is no workflow directory):
# does a remedy stop PPO's log-std drift? PPO n = 8, seed 0, 2000 updates of the default budget's
# rollouts (the drift is ~ +0.35 log-std per 1000 updates at the paper budget), the code of
# commit.txt, two trainings at a time, each from the config beside this script. From the
# repository, with softarm on PATH (its .venv activated):
#   bash docs/results/ablation/remedies/long_ppo_n8/run.sh WORKDIR
# trains into WORKDIR/runs, evaluates every checkpoint into WORKDIR/curves and logs into WORKDIR
# (logs_*.txt, times.txt, mlflow.db). WORKDIR may not lie inside docs/: a published folder is
# data, and nothing is written into it. The script stops at its first error.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd -P)
docs=$(cd "$here/../../../.." && pwd -P)
if [[ $# -ne 1 ]]; then
  echo "usage: run.sh WORKDIR (a folder outside $docs)" >&2
  exit 2
fi
work=$(realpath -m -- "$1")
if [[ "$work/" == "$docs/"* ]]; then
  echo "run.sh: WORKDIR $1 lies inside $docs: a published folder is data; write the run elsewhere" >&2
  exit 2
fi
if ! command -v softarm > /dev/null; then
  echo "run.sh: softarm is not on PATH (activate the repository's .venv)" >&2
  exit 2
fi
mkdir -p -- "$work"
cd -- "$work"
export MLFLOW_TRACKING_URI="sqlite:///$work/mlflow.db"

remedy() {  # one variant: its training, then every checkpoint's evaluation
  local v=$1 s
  s=$(date +%s)
  softarm train --arch ppo --n 8 --seed 0 --config "$here/$v.yaml" --out "runs/$v" --no-progress > "logs_$v.txt" 2>&1
  softarm evaluate-curve --run "runs/$v" --scenario nominal --episodes 100 --eval-seed 1000 \
    --config "$here/$v.yaml" --out "curves/$v" >> "logs_$v.txt" 2>&1
  echo "$v rc=0 wall_s=$(($(date +%s) - s))" >> times.txt
}

start=$(date +%s)
echo "start $(date -u +%FT%TZ)" >> times.txt
for pair in "base log_std_max" "entropy_per_dim entropy_squashed"; do
  pids=()
  for v in $pair; do
    remedy "$v" &
    pids+=($!)
  done
  for pid in "${pids[@]}"; do
    if ! wait "$pid"; then  # a variant failed: stop the other, and the script
      for other in "${pids[@]}"; do
        pkill -TERM -P "$other" 2> /dev/null || true  # its softarm, then the subshell
        kill "$other" 2> /dev/null || true
      done
      echo "run.sh: a training or evaluation of ($pair) failed: see $work/logs_*.txt" >&2
      exit 1
    fi
  done
done
echo "all wall_s=$(($(date +%s) - start)) end $(date -u +%FT%TZ)" >> times.txt
