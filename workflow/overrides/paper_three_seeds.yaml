# The paper-budget grid with three trainings per cell, as one published folder
# (docs/results/paper_seeds): seed 0's run (docs/results/paper_budget, trained in bf16) and seeds
# 1 and 2 (paper_seeds.yaml, precision auto: fp32 on a CPU without native bf16 kernels), so that
# its tables and figures are statistics over trainings. It trains nothing: the folder is made by
#   softarm workflow publish --from paper_seeds --out docs/results/paper_seeds
#   softarm workflow publish --from docs/results/paper_budget --add --n 2 --out docs/results/paper_seeds
# (--n: the section counts whose seeds 1 and 2 have finished) and remade from its lake by
#   snakemake --cores 2 --directory docs/results/paper_seeds --configfile config.yaml \
#     workflow/overrides/paper.yaml workflow/overrides/paper_three_seeds.yaml \
#     --config from_lake=true 'grid={n: [2]}'
budget: paper
grid:
  archs: [ppo, mappo]
  n: [2, 3, 4, 6, 8, 12]
  seeds: [0, 1, 2]
  scenarios: [nominal, disturbance, actuator_failure]
  baselines: [random, scripted]
