# The comparison on a distribution of tasks (docs/interpretation.md, "The task family"): PPO,
# MAPPO and the two ablations of MAPPO, n in {2, 4, 8, 12}, 5 training seeds, at the default
# budget, precision auto. Every episode has its own target, the tip of an arc of the rod's length
# bent by 0.3-1.5 rad in any plane (training: the training's stream; evaluation: held-out targets,
# the episode's own stream); success means holding the 3 cm ball for 50 control steps (0.1 s);
# the push (onset step 10-100, 1-3 N s, any direction perpendicular to the rod) and the failed
# actuator (any, dead from a step in 0-100) are drawn per episode. The baselines are the reference
# lines (the scripted controller aims at each episode's own target). Run it in its own directory:
#   snakemake --cores 2 --snakefile $PWD/Snakefile --directory workspace \
#     --configfile config.yaml workflow/overrides/workspace.yaml
grid:
  archs: [ppo, mappo, ippo, mappo_nomsg]
  n: [2, 4, 8, 12]
  seeds: [0, 1, 2, 3, 4]
  scenarios: [nominal, disturbance, actuator_failure]
  baselines: [random, scripted]
train: {precision: auto}
env:
  task:
    target_mode: sampled
    target_theta: [0.3, 1.5]
    target_phi: [0.0, 6.283185307179586]
    success: hold
    hold_steps: 50
  disturbance: {step_range: [10, 100], impulse_range: [1.0, 3.0], random_direction: true}
  failure: {random_actuator: true, step_range: [0, 100]}
