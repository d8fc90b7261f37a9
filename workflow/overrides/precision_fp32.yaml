# Precision study (docs/results/precision.md), fp32 arm: run in its own directory, e.g.
#   snakemake --cores 2 --snakefile $PWD/Snakefile --directory study/fp32 \
#     --configfile config.yaml workflow/overrides/precision_fp32.yaml -- <nominal episode partitions>
grid:
  archs: [ppo, mappo]
  n: [2, 8, 12]
  seeds: [0, 1, 2]
  scenarios: [nominal]
  baselines: []
train: {precision: fp32}
