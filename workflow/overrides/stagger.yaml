# Issue 10 item 5a (docs/results/ablation.md): the training arms' episode phases staggered at the
# start. Base: the ablation grid's ppo/mappo cells (same budget, precision and seeds). Run it in its own
# directory, e.g.
#   snakemake --cores 2 --snakefile $PWD/Snakefile --directory remedies/stagger \
#     --configfile config.yaml workflow/overrides/stagger.yaml
grid:
  archs: [ppo, mappo]
  n: [2, 8]
  seeds: [0, 1, 2]
  scenarios: [nominal, disturbance, actuator_failure]
  baselines: []
train: {precision: auto, stagger_arms: true}
