$schema: "https://json-schema.org/draft/2020-12/schema"
description: >-
  softarm workflow configuration (config.yaml). The Snakefile validates it, filling the
  defaults below, before any job runs; a misspelt key, an unknown arch or scenario, an n
  outside 1..12, a non-positive budget or a wrong type stops the run naming the key. The
  env and train sections are checked further against softarm's typed parameter sets.
type: object
additionalProperties: false
definitions:
  count:
    type: integer
    minimum: 1
  train_budget:
    type: object
    description: Training budget of one (arch, n, seed) run (softarm.rl.hparams.Budget).
    additionalProperties: false
    properties:
      updates: {$ref: "#/definitions/count", description: "PPO updates (one rollout each); the last one is checkpointed.", default: 1000}
      rollout_steps: {$ref: "#/definitions/count", description: "Env steps per update over all arms.", default: 2000}
      num_arms: {$ref: "#/definitions/count", description: "Arms simulated side by side.", default: 16}
      checkpoint_every: {$ref: "#/definitions/count", description: "A checkpoint every this many updates (paper: 200).", default: 200}
    required: [updates, rollout_steps, num_arms, checkpoint_every]
  eval_budget:
    type: object
    description: Evaluation budget.
    additionalProperties: false
    properties:
      episodes: {$ref: "#/definitions/count", description: "Episodes of each learned cell's final checkpoint per scenario (paper: 10000).", default: 1000}
      baseline_episodes: {$ref: "#/definitions/count", description: "Episodes of each baseline cell (random, scripted) per scenario (paper: 1000; docs/interpretation.md gives the success CI this buys).", default: 1000}
      curve_episodes: {$ref: "#/definitions/count", description: "Episodes per checkpoint for the learning curves.", default: 100}
      step_episodes: {$ref: "#/definitions/count", description: "Episodes per final evaluation whose steps are recorded (snapshots).", default: 20}
    required: [episodes, baseline_episodes, curve_episodes, step_episodes]
  preset:
    type: object
    description: One budget preset.
    additionalProperties: false
    properties:
      train: {$ref: "#/definitions/train_budget"}
      evaluate: {$ref: "#/definitions/eval_budget"}
    required: [train, evaluate]
properties:
  budget:
    type: string
    enum: [smoke, default, paper]
    default: default
    description: Budget preset of this run (snakemake --config budget=paper).
  grid:
    type: object
    description: The cells of the study.
    additionalProperties: false
    default: {}
    properties:
      archs:
        type: array
        description: Learners; ppo is the centralised policy, mappo the distributed one.
        items: {type: string, enum: [ppo, mappo]}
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
        description: Evaluation scenarios (1 nominal, 2 disturbance, 3 actuator failure, every n).
        items: {type: string, enum: [nominal, disturbance, actuator_failure]}
        minItems: 1
        uniqueItems: true
        default: [nominal, disturbance, actuator_failure]
      baselines:
        type: array
        description: Baseline policies evaluated per (n, scenario).
        items: {type: string, enum: [random, scripted]}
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
    description: The budget presets.
    additionalProperties: false
    properties:
      smoke: {$ref: "#/definitions/preset", description: "Minutes, for the tests."}
      default: {$ref: "#/definitions/preset", description: "One 2-core machine, under 30 min (docs/workflow.md, Measured)."}
      paper: {$ref: "#/definitions/preset", description: "The paper's scale (10,000 updates, 10,000 episodes)."}
    required: [smoke, default, paper]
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
  report:
    type: object
    description: Aggregation settings.
    additionalProperties: false
    default: {}
    properties:
      n_boot: {$ref: "#/definitions/count", default: 1000, description: "Bootstrap draws per confidence interval."}
      render_n: {type: integer, minimum: 1, maximum: 12, default: 8, description: "n of the GIFs and the snapshot figure (the largest grid n if absent)."}
required: [budget, grid, budgets]
