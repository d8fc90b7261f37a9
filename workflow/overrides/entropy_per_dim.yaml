# An exploration remedy (docs/results/ablation.md): the entropy bonus per action dimension (a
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
# The published study docs/results/ablation/remedies/entropy_per_dim (docs/results/README.md): its own tables
# and its comparison with the ablation grid's runs (the published folder two levels up), remade
# from the lakes by (only the nominal scenario was run; log_std needs the checkpoints: not remade)
#   snakemake study --cores 2 --forceall --directory docs/results/ablation/remedies/entropy_per_dim --configfile config.yaml \
#     workflow/overrides/entropy_per_dim.yaml --config from_lake=true 'grid={scenarios: [nominal]}'
study:
  label: entropy_per_dim
  targets: [results/tables/sample_efficiency.md, results/tables/aggregate.md, results/tables/log_std.md]
  compare:
    label: grid
    workdir: ../..
    note: "train: {precision: bf16} plus workflow/overrides/entropy_per_dim.yaml's one key, against the ablation grid's runs of the same seeds (default budget)."
