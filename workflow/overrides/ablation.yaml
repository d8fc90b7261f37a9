# Ablations of MAPPO (docs/results/ablation.md, docs/interpretation.md): which ingredient
# explains MAPPO's results, at the default budget, 5 training seeds per cell; precision auto:
# bf16 where the CPU has native bf16 kernels (the published run was bf16), fp32 elsewhere
# (docs/results/precision.md: learning within noise of fp32):
#   snakemake --cores 2 --configfile config.yaml workflow/overrides/ablation.yaml
grid:
  archs: [ppo, mappo, ippo, mappo_nomsg]
  n: [2, 4, 8, 12]
  seeds: [0, 1, 2, 3, 4]
  scenarios: [nominal, disturbance, actuator_failure]
  baselines: [random, scripted]
train: {precision: auto}
