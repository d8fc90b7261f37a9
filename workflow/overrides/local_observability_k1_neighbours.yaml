# Local observability, one setting of four (docs/interpretation.md, "Local observation and
# message topologies"): do messages matter when agent i observes only its own section, the
# target and the k sections on either side? env.observation and train.messages hold for a whole
# workflow directory, so each setting is one override, run in a directory of its own:
#   local_observability_k0.yaml             k = 0, mean-field messages: mappo, mappo_nomsg, ippo
#   local_observability_k1.yaml             k = 1, mean-field messages: mappo, mappo_nomsg, ippo
#   local_observability_k0_neighbours.yaml  k = 0, chain messages, 1 round: mappo
#   local_observability_k1_neighbours.yaml  k = 1, chain messages, 1 round: mappo
# each on n in {4, 8, 12}, 5 seeds, three scenarios, default budget, precision auto, as the
# ablation grid. The full-observation runs (ppo, mappo, mappo_nomsg, ippo) and the baselines are
# not rerun: they are the published ablation lake's (docs/results/ablation/results/lake), same
# budget and seeds; ppo sees the whole state under any observation. The four directories:
#   for s in k0 k1 k0_neighbours k1_neighbours; do
#     snakemake --cores 2 --snakefile $PWD/Snakefile --directory local_observability/$s \
#       --configfile config.yaml workflow/overrides/local_observability_$s.yaml
#     softarm workflow publish --from local_observability/$s --out docs/results/local_observability/$s
#   done
# and the comparison of the five settings (k0's study.settings: the siblings and the ablation):
#   snakemake study --cores 2 --directory docs/results/local_observability/k0 --configfile config.yaml \
#     workflow/overrides/local_observability_k0.yaml --config from_lake=true
# Each directory's results/lake holds its setting's runs under the plain arch names: keep the
# lakes apart (merged into one another or into the ablation lake, arch/n/seed would collide).
# This one: k = 1, neighbours messages.
env:
  observation: {kind: local, neighbours: 1}
train: {precision: auto, messages: neighbours, message_rounds: 1}
grid:
  archs: [mappo]
  n: [4, 8, 12]
  seeds: [0, 1, 2, 3, 4]
  scenarios: [nominal, disturbance, actuator_failure]
  baselines: []  # the ablation lake has them (they depend on neither option)
