# Issue 10 item 6 (docs/results/ablation.md): the entropy bonus on the tanh-squashed
# distribution, which falls as the actions saturate.
# Base: the ablation grid's ppo/mappo cells (same budget, precision and seeds). Run it in its own
# directory, e.g.
#   snakemake --cores 2 --snakefile $PWD/Snakefile --directory remedies/entropy_squashed \
#     --configfile config.yaml workflow/overrides/entropy_squashed.yaml
grid:
  archs: [ppo, mappo]
  n: [2, 8]
  seeds: [0, 1, 2]
  scenarios: [nominal, disturbance, actuator_failure]
  baselines: []
train: {precision: auto, entropy: squashed}
