# Issue 10 item 6 (docs/results/ablation.md): the entropy bonus per action dimension (a
# head's Gaussian entropy divided by its dimensions: 3n for PPO, 3 for a MAPPO agent).
# Base: the ablation grid's ppo/mappo cells (same budget, precision and seeds). Run it in its own
# directory, e.g.
#   snakemake --cores 2 --snakefile $PWD/Snakefile --directory remedies/entropy_per_dim \
#     --configfile config.yaml workflow/overrides/entropy_per_dim.yaml
grid:
  archs: [ppo, mappo]
  n: [2, 8]
  seeds: [0, 1, 2]
  scenarios: [nominal, disturbance, actuator_failure]
  baselines: []
train: {precision: auto, entropy: per_dim}
