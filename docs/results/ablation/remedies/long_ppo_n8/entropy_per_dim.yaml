# softarm workflow configuration. Every key is described, with its default, in
# workflow/schemas/config.schema.yaml; the Snakefile validates this file before any job runs.

# Budget preset used by this run: smoke (tests), default (one machine), paper (full scale);
# the presets are softarm/budgets.py's, and budgets: below overrides single fields of them.
budget: default

grid:
  archs: [ppo, mappo]
  n: [2, 3, 4, 6, 8, 12]
  seeds: [0]
  scenarios: [nominal, disturbance, actuator_failure]
  baselines: [random, scripted]

# Overrides of softarm.config.EnvConfig; empty = the documented defaults (docs/physics.md).
env:
  physics: {}
  task: {}
  disturbance: {}
  failure: {}

# Overrides of the PPO/MAPPO hyperparameters (defaults = the paper's table).
train: {precision: bf16, entropy: per_dim}

# How evaluations act: the noise streams' seed, and sampled (false) or mean (true) actions.
evaluation: {seed: 1000, deterministic: false}

# MLflow store; sqlite:///mlflow.db is mlflow.db in the workflow root (`mlflow ui` finds it).
tracking: {uri: "sqlite:///mlflow.db"}

# Minutes of wall time between a training's extra resume checkpoints (0 = none); changes rerun nothing.
checkpoint_minutes: 10

# true: tables and figures from a published results folder (`softarm workflow publish`), no training.
from_lake: false

# Bootstrap draws per CI; n of the GIFs and snapshots (the largest grid n if not in the grid).
report: {n_boot: 1000, render_n: 8}

# Overrides of the budget presets, e.g. {paper: {train: {updates: 5000}, evaluate: {episodes: 2000}}}.
budgets: {default: {train: {updates: 2000, checkpoint_every: 250}}}
