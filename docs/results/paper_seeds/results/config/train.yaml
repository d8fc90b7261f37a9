budgets:
  paper:
    train:
      checkpoint_every: 200
      num_arms: 32
      rollout_steps: 2000
      updates: 10000
env:
  disturbance: {}
  failure: {}
  physics: {}
  task: {}
train:
  precision: auto
