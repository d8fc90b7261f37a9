# Three training seeds per (arch, n): snakemake --cores 2 --configfile config.yaml workflow/overrides/three_seeds.yaml
grid:
  archs: [ppo, mappo]
  n: [2, 3, 4, 6, 8, 12]
  seeds: [0, 1, 2]
  scenarios: [nominal, disturbance, actuator_failure]
  baselines: [random, scripted]
