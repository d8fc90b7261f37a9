$schema: "https://json-schema.org/draft/2020-12/schema"
description: >-
  softarm workflow configuration (config.yaml). The Snakefile validates it, filling the
  defaults below, before any job runs; a misspelt key, an n outside 1..12, a non-positive
  budget or a wrong type stops the run naming the key. The names (archs, scenarios,
  baselines, budget presets) and the env, train and budgets values are checked further
  against softarm's own (softarm.configcheck.validate_workflow_config). Every number has a
  finite range (a maximum here; the env, train and budgets fields' ranges are in their
  docstrings), so a value that would overflow or never end inside a job stops the run first.
type: object
additionalProperties: false
definitions:
  count:
    type: integer
    minimum: 1
    maximum: 10000000
  seed:
    type: integer
    minimum: 0
    maximum: 4294967295
    description: A seed, 0..2**32 - 1 (softarm.config.SEED_MAX, what numpy.random.seed takes).
  train_budget:
    type: object
    description: Overrides of a preset's training budget (softarm.budgets.TrainBudget, a docstring per field).
    additionalProperties: false
    properties:
      updates: {$ref: "#/definitions/count", description: "PPO updates (one rollout each); the last one is checkpointed; 1..10000000."}
      rollout_steps: {$ref: "#/definitions/count", maximum: 1000000, description: "Env steps per update over all arms; 1..1000000."}
      num_arms: {$ref: "#/definitions/count", maximum: 4096, description: "Arms simulated side by side; 1..4096."}
      checkpoint_every: {$ref: "#/definitions/count", description: "A checkpoint every this many updates; 1..10000000."}
  eval_budget:
    type: object
    description: Overrides of a preset's evaluation budget (softarm.budgets.EvalBudget, a docstring per field).
    additionalProperties: false
    properties:
      episodes: {$ref: "#/definitions/count", description: "Episodes of each learned cell's final checkpoint per scenario; 1..10000000."}
      baseline_episodes: {$ref: "#/definitions/count", description: "Episodes of each baseline cell per scenario; 1..10000000."}
      curve_episodes: {$ref: "#/definitions/count", description: "Episodes per checkpoint for the learning curves; 1..10000000."}
      curve_every: {$ref: "#/definitions/count", description: "The curves evaluate the checkpoints whose update is a multiple of this, and the last; 1..10000000."}
      step_episodes: {$ref: "#/definitions/count", maximum: 100000, description: "Episodes per final evaluation whose steps are recorded (snapshots); 1..100000."}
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
          one, ippo and mappo_nomsg the ablations of MAPPO, ppo_shaped and mappo_team the two
          trained on the other's reward (train.reward; docs/interpretation.md).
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
        description: Training seeds (a wildcard; CIs bootstrap over them), each 0..4294967295.
        items: {$ref: "#/definitions/seed"}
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
    description: >-
      Overrides of softarm.config.EnvConfig (unknown keys are rejected by softarm; each number's
      range is in its field's docstring and checked by softarm before any job).
    additionalProperties: false
    default: {}
    properties:
      physics:
        type: object
        description: >-
          Rod material, geometry and integration (PhysicsParams), including n_elements, the
          rod's element count (12, the paper's; at least every n of grid.n; 1..1000).
        default: {}
      task:
        type: object
        description: >-
          Reaching task (TaskParams) and its family (docs/interpretation.md, "The task family"):
          target_mode fixed (the paper's target) | sampled (per episode, the tip of an arc of
          bending angle in target_theta and plane in target_phi) | moving (a smooth path of such
          tips, target_frequency); start rest | perturbed (a bent shape, start_theta); success
          reach (the paper's) | hold (hold_steps consecutive steps within the radius) | none
          (tracking: every episode runs to the horizon). Ranges are [low, high] lists.
        default: {}
      disturbance:
        type: object
        description: >-
          Scenario 2 impulse (DisturbanceParams); drawn per episode where set: step_range
          (onset), impulse_range (N s), random_direction (perpendicular to the rod at rest).
        default: {}
      failure:
        type: object
        description: >-
          Scenario 3 failed actuator (FailureParams); drawn per episode where set:
          random_actuator (among 0..n-1), step_range (onset).
        default: {}
      observation:
        type: object
        description: >-
          What agent i of mappo, mappo_nomsg and ippo observes (ObservationParams;
          docs/interpretation.md): kind full, the paper's o_i = [id_i, p_i, f_i, g, p_-i, f_-i]
          (absent: full), or kind local with neighbours k, o_i = [id_i, p_i, f_i, g] and the
          sections within k of i along the arm, zero-padded with a mask at the ends; k in 0..n-1
          for every n of grid.n. The centralised critic and ppo see the state either way. No
          default is filled in, so a config without it trains exactly as before.
        additionalProperties: false
        properties:
          kind: {type: string, description: "full or local (softarm.config.OBSERVATIONS)."}
          neighbours: {type: [integer, "null"], minimum: 0, maximum: 11, description: "k of kind local, 0..n-1; null with full."}
  train:
    type: object
    description: >-
      Overrides of the PPO/MAPPO hyperparameters (softarm.rl.hparams.Hyperparams; each number's
      range is in its field's docstring and checked by softarm before any job), e.g. reward:
      paper | team | shaped, what the learners are trained on.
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
      seed: {$ref: "#/definitions/seed", default: 1000, description: "Evaluation seed (noise streams of the episodes); 0..4294967295."}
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
    maximum: 100000
    default: 10
    description: >-
      A training also saves its state (into its run folder's resume/) every this many minutes of
      wall time, so a SIGKILL or power loss costs at most that much; 0 = only the budget's
      checkpoint_every; at most 100000. A job resource, not a parameter: changing it reruns nothing.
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
      n_boot: {$ref: "#/definitions/count", maximum: 1000000, default: 1000, description: "Bootstrap draws per confidence interval; 1..1000000."}
      render_n: {type: integer, minimum: 1, maximum: 12, default: 8, description: "n of the GIFs and the snapshot figure (the largest grid n if absent)."}
  study:
    type: object
    description: >-
      A published study's own outputs (workflow/rules/studies.smk, docs/results/README.md): what
      `snakemake study` makes in the workflow directory. Read by no rule of `rule all`.
    additionalProperties: false
    default: {}
    properties:
      label:
        type: string
        pattern: "^[a-z][a-z0-9_]*$"
        description: "This directory's name in a comparison with the base (the variant, e.g. stagger)."
      targets:
        type: array
        items: {type: string}
        default: []
        description: "Files the study holds, relative to the workflow directory (e.g. results/tables/aggregate.md)."
      compare:
        type: object
        description: >-
          The base workflow directory this one's runs are compared with, cell by cell (softarm report
          compare), and whose same cells get their own aggregate and sample-efficiency tables.
        additionalProperties: false
        required: [label, workdir]
        properties:
          label: {type: string, pattern: "^[a-z][a-z0-9_]*$", description: "The base's name in the comparison (e.g. grid)."}
          workdir: {type: string, description: "The base workflow directory, relative to this one (e.g. ../.. for a remedy's folder)."}
          note: {type: string, default: "", description: "A line appended to the comparison's Markdown table (how it was run)."}
          factor:
            type: string
            enum: [precision, cpu_model, cpu_capability, torch_version, code_hash, config_hash, commit, budget, observation, messages, reward, evaluation]
            default: config_hash
            description: >-
              The recorded key the two directories' runs are meant to differ in (softarm.rl.provenance,
              or the evaluation mode): config_hash for a training setting. Every other recorded
              difference is listed under the comparison, which is then worded as an association.
      settings:
        type: object
        description: >-
          The local-observability study (softarm report observability, rule observability): each
          setting's workflow directory, relative to this one ("." is this one), by its label, one of
          full, k0, k1, k0_neighbours, k1_neighbours (softarm.report.observability.SETTINGS; another label
          stops the run). Each directory's final evaluations of the archs the study compares there
          are read on this grid's n, seeds and scenarios; `snakemake study` then makes
          results/tables/observability.md and .csv and results/figures/observability.png. A label
          set to null is left out, and in this directory only the archs of this grid are read (a
          reduced run: the comparisons without runs are listed as not run).
        additionalProperties: {type: [string, "null"]}
        default: {}
required: [budget, grid]
