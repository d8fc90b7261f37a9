#!/usr/bin/env bash
# Issue 10 item 6: does a remedy stop PPO's log-std drift? PPO n = 8, seed 0, 2000 updates of the
# default budget's rollouts (the drift is ~ +0.35 log-std per 1000 updates at the paper budget),
# the grid's code (main at commit.txt), two trainings at a time.
set -uo pipefail
. /work/devvenv/bin/activate
export PYTHONPATH=/work/longrun/src MLFLOW_TRACKING_URI=sqlite:////work/longrun/mlflow.db
cd /work/longrun
start=$(date +%s); echo "start $(date -u +%FT%TZ)" >> times.txt
for pair in "base log_std_max" "entropy_per_dim entropy_squashed"; do
  for v in $pair; do
    ( s=$(date +%s); softarm train --arch ppo --n 8 --seed 0 --config $v.yaml --out runs/$v --no-progress > logs_$v.txt 2>&1 &&
        softarm evaluate-curve --run runs/$v --scenario nominal --episodes 100 --eval-seed 1000 --config $v.yaml --out curves/$v >> logs_$v.txt 2>&1
      echo "$v rc=$? wall_s=$(( $(date +%s) - s ))" >> times.txt ) &
  done
  wait
done
echo "all wall_s=$(( $(date +%s) - start )) end $(date -u +%FT%TZ)" >> times.txt
