budgets:
  default:
    train:
      checkpoint_every: 25
      num_arms: 32
      rollout_steps: 2000
      updates: 300
env:
  disturbance: {}
  failure: {}
  physics: {}
  task: {}
train:
  entropy: squashed
  precision: bf16
