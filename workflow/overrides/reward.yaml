# Architecture against reward (docs/interpretation.md, "The reward, apart from the architecture"):
# the 2 x 2 of PPO and MAPPO, each on the team reward r and on the agents' shaped rewards r_i:
#   ppo         PPO on r               (the paper's)
#   ppo_shaped  PPO on mean_i r_i      (train.reward: shaped)
#   mappo       MAPPO, agent i on r_i  (the paper's)
#   mappo_team  MAPPO, every agent on r (train.reward: team)
# on the paper's fixed task at the default budget, n in {4, 8, 12}, 5 training seeds, three
# scenarios. All four cells train in one workflow directory with the same code and one explicit
# precision, fp32 (a run keeps the precision it began in, so auto would mix them across machines);
# the ppo and mappo of other lakes are not reused. Run it in its own directory (where the machine
# cannot carry it all, n in {4, 12} first: --config 'grid={n: [4, 12]}', then the rest):
#   snakemake --cores 2 --snakefile $PWD/Snakefile --directory reward \
#     --configfile config.yaml workflow/overrides/reward.yaml
#   softarm workflow publish --from reward --out docs/results/reward
# and remake its tables and figures from the published lake:
#   snakemake --cores 2 --forceall --directory docs/results/reward \
#     --configfile config.yaml workflow/overrides/reward.yaml --config from_lake=true
# Its lake holds ppo and mappo under their plain names: keep it apart from the other lakes.
budget: default
grid:
  archs: [ppo, ppo_shaped, mappo, mappo_team]
  n: [4, 8, 12]
  seeds: [0, 1, 2, 3, 4]
  scenarios: [nominal, disturbance, actuator_failure]
  baselines: [random, scripted]
train: {precision: fp32}
