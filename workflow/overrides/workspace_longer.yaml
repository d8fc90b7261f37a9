# The task distribution at three times the default budget (900 updates, 1.8 M env steps per
# training), for the cells whose curves still rose at 300 updates: PPO and MAPPO at n = 2, 5 seeds.
# Stacked on workspace.yaml, in its own directory; a checkpoint and a curve point every 50 updates.
#   snakemake --cores 2 --snakefile $PWD/Snakefile --directory workspace_longer \
#     --configfile config.yaml workflow/overrides/workspace.yaml workflow/overrides/workspace_longer.yaml
grid:
  archs: [ppo, mappo]
  n: [2]
  seeds: [0, 1, 2, 3, 4]
budgets:
  default:
    train: {updates: 900, checkpoint_every: 50}
    evaluate: {curve_every: 50}
