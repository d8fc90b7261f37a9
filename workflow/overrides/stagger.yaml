# A training detail (docs/results/ablation.md): the training arms' episode phases staggered at the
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
# The published study docs/results/ablation/remedies/stagger (docs/results/README.md): its own tables
# and its comparison with the ablation grid's runs (the published folder two levels up), remade
# from the lakes by (only the nominal scenario was run; log_std needs the checkpoints: not remade)
#   snakemake study --cores 2 --forceall --directory docs/results/ablation/remedies/stagger --configfile config.yaml \
#     workflow/overrides/stagger.yaml --config from_lake=true 'grid={scenarios: [nominal]}'
study:
  label: stagger
  targets: [results/tables/sample_efficiency.md, results/tables/aggregate.md, results/tables/log_std.md]
  compare:
    label: grid
    workdir: ../..
    note: "train: {precision: bf16} plus workflow/overrides/stagger.yaml's one key, against the ablation grid's runs of the same seeds (default budget)."
