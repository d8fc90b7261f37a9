# Issue 10 item 6 (docs/results/ablation.md): the policy's log-std bounded above by 0
# (sigma <= 1 in pre-tanh space: noise alone saturates a zero-mean force 0.8 % of the time).
# Base: the ablation grid's ppo/mappo cells (same budget, precision and seeds). Run it in its own
# directory, e.g.
#   snakemake --cores 2 --snakefile $PWD/Snakefile --directory remedies/log_std_max \
#     --configfile config.yaml workflow/overrides/log_std_max.yaml
grid:
  archs: [ppo, mappo]
  n: [2, 8]
  seeds: [0, 1, 2]
  scenarios: [nominal, disturbance, actuator_failure]
  baselines: []
train: {precision: auto, log_std_max: 0.0}
