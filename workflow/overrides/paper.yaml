# The published paper-budget run (docs/results/paper_budget/): the paper's protocol (10,000
# updates x 2016 env steps per training, checkpoints every 200 updates, 10,000 evaluation
# episodes per cell) on the full grid of config.yaml. Precision auto: bf16 where the CPU has native
# bf16 kernels (seed 0 was), fp32 elsewhere (docs/results/precision.md):
#   snakemake --cores 2 --configfile config.yaml workflow/overrides/paper.yaml
budget: paper
train: {precision: auto}
