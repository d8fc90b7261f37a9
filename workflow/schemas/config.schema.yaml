$schema: "https://json-schema.org/draft/2020-12/schema"
description: >-
  softarm workflow configuration (config.yaml). The Snakefile validates it, filling the
  defaults below, before any job runs; a misspelt key, an n outside 1..12, a non-positive
  budget or a wrong type stops the run naming the key. The names (archs, scenarios,
  baselines, budget presets) and the env, train and budgets values are checked further
  against softarm's own (softarm.configfile.validate_workflow_config).
type: object
additionalProperties: false
definitions:
  count:
    type: integer
    minimum: 1
  train_budget:
    type: object
    description: Overrides of a preset's training budget (softarm.budgets.TrainBudget, a docstring per field).
    additionalProperties: false
    properties:
      updates: {$ref: "#/definitions/count", description: "PPO updates (one rollout each); the last one is checkpointed."}
      rollout_steps: {$ref: "#/definitions/count", description: "Env steps per update over all arms."}
      num_arms: {$ref: "#/definitions/count", description: "Arms simulated side by side."}
      checkpoint_every: {$ref: "#/definitions/count", description: "A checkpoint every this many updates."}
  eval_budget:
    type: object
    description: Overrides of a preset's evaluation budget (softarm.budgets.EvalBudget, a docstring per field).
    additionalProperties: false
    properties:
      episodes: {$ref: "#/definitions/count", description: "Episodes of each learned cell's final checkpoint per scenario."}
      baseline_episodes: {$ref: "#/definitions/count", description: "Episodes of each baseline cell per scenario."}
      curve_episodes: {$ref: "#/definitions/count", description: "Episodes per checkpoint for the learning curves."}
      curve_every: {$ref: "#/definitions/count", description: "The curves evaluate the checkpoints whose update is a multiple of this, and the last."}
      step_episodes: {$ref: "#/definitions/count", description: "Episodes per final evaluation whose steps are recorded (snapshots)."}
  preset:
    type: object
    description: Overrides of one budget preset.
    additionalProperties: false
    properties:
      train: {$ref: "#/definitions/train_budget"}
      evaluate: {$ref: "#/definitions/eval_budget"}
properties:
  budget:
    type: string
    default: default
    description: Budget preset of this run (snakemake --config budget=paper), one of softarm.budgets.PRESETS.
  grid:
    type: object
    description: The cells of the study.
    additionalProperties: false
    default: {}
    properties:
      archs:
        type: array
        description: >-
          Learners (softarm.config.ARCHS); ppo is the centralised policy, mappo the distributed
          one, ippo and mappo_nomsg the ablations of MAPPO (docs/interpretation.md).
        items: {type: string}
        minItems: 1
        uniqueItems: true
        default: [ppo, mappo]
      n:
        type: array
        description: Numbers of sections (forcing points / agents).
        items: {type: integer, minimum: 1, maximum: 12}
        minItems: 1
        uniqueItems: true
        default: [2, 3, 4, 6, 8, 12]
      seeds:
        type: array
        description: Training seeds (a wildcard; CIs bootstrap over them).
        items: {type: integer, minimum: 0}
        minItems: 1
        uniqueItems: true
        default: [0]
      scenarios:
        type: array
        description: Evaluation scenarios (softarm.config.SCENARIOS; 1 nominal, 2 disturbance, 3 actuator failure, every n).
        items: {type: string}
        minItems: 1
        uniqueItems: true
        default: [nominal, disturbance, actuator_failure]
      baselines:
        type: array
        description: Baseline policies evaluated per (n, scenario) (softarm.config.BASELINES).
        items: {type: string}
        uniqueItems: true
        default: [random, scripted]
  env:
    type: object
    description: Overrides of softarm.config.EnvConfig (unknown keys are rejected by softarm).
    additionalProperties: false
    default: {}
    properties:
      physics: {type: object, description: "Rod material, geometry and integration (PhysicsParams).", default: {}}
      task: {type: object, description: "Reaching task (TaskParams).", default: {}}
      disturbance: {type: object, description: "Scenario 2 impulse (DisturbanceParams).", default: {}}
      failure: {type: object, description: "Scenario 3 failed actuator (FailureParams).", default: {}}
  train:
    type: object
    description: Overrides of the PPO/MAPPO hyperparameters (softarm.rl.hparams.Hyperparams).
    default: {}
  budgets:
    type: object
    description: >-
      Overrides of the budget presets (softarm.budgets.PRESETS: smoke, minutes, for the tests;
      default, one 2-core machine; paper, the paper's scale), by preset name.
    default: {}
    additionalProperties: {$ref: "#/definitions/preset"}
  evaluation:
    type: object
    description: How the evaluations act.
    additionalProperties: false
    default: {}
    properties:
      seed: {type: integer, minimum: 0, default: 1000, description: "Evaluation seed (noise streams of the episodes)."}
      deterministic: {type: boolean, default: false, description: "Mean action instead of sampling the Tanh-Gaussian."}
  tracking:
    type: object
    description: MLflow tracking.
    additionalProperties: false
    default: {}
    properties:
      uri: {type: string, default: "sqlite:///mlflow.db", description: "Tracking URI; the default is mlflow.db in the workflow root (mlflow ui finds it)."}
  checkpoint_minutes:
    type: integer
    minimum: 0
    default: 10
    description: >-
      A training also saves its state (into its run folder's resume/) every this many minutes of
      wall time, so a SIGKILL or power loss costs at most that much; 0 = only the budget's
      checkpoint_every. A job resource, not a parameter: changing it reruns nothing.
  from_lake:
    type: boolean
    default: false
    description: >-
      Make the tables and figures from the results already in the workflow directory (a folder
      written by `softarm workflow publish`), without training or evaluating: the training and
      evaluation rules are left out, and so are the snapshot figure, the GIFs and the MLflow
      evaluations, which need the per-step lake, the checkpoints and a store.
  report:
    type: object
    description: Aggregation settings.
    additionalProperties: false
    default: {}
    properties:
      n_boot: {$ref: "#/definitions/count", default: 1000, description: "Bootstrap draws per confidence interval."}
      render_n: {type: integer, minimum: 1, maximum: 12, default: 8, description: "n of the GIFs and the snapshot figure (the largest grid n if absent)."}
required: [budget, grid]
