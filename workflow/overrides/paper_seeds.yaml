# Seeds 1 and 2 of the paper-budget grid (docs/results/paper_budget/): with seed 0's published
# run, three trainings per (arch, n, scenario). Run it in its own directory, the paper's three
# regimes first (n = 2: PPO ahead, 6: PPO at 0 %, 12: MAPPO ahead), then the rest of the grid:
#   snakemake --cores 2 --snakefile $PWD/Snakefile --directory paper_seeds \
#     --configfile config.yaml workflow/overrides/paper.yaml workflow/overrides/paper_seeds.yaml \
#     --config 'grid={n: [2, 6, 12]}'
# then merge them into the published folder and remake its tables and figures from all seeds:
#   softarm workflow publish --from paper_seeds --add --out docs/results/paper_budget
budget: paper
train: {precision: fp32}  # kept when a run resumes on another CPU (bf16 is 10x slower without native kernels)
grid:
  archs: [ppo, mappo]
  n: [2, 3, 4, 6, 8, 12]
  seeds: [1, 2]
  scenarios: [nominal, disturbance, actuator_failure]
  baselines: []  # seed 0's run has them (they do not depend on a training)
