# The published paper-budget run (docs/results/paper_budget/): the paper's protocol (10,000
# updates x 2016 env steps per training, checkpoints every 200 updates, 10,000 evaluation
# episodes per cell) on the full grid of config.yaml, trained in bf16 (docs/results/precision.md):
#   snakemake --cores 2 --configfile config.yaml workflow/overrides/paper.yaml
budget: paper
train: {precision: bf16}
