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
  observation:
    kind: local
    neighbours: 1
  physics: {}
  task: {}
train:
  message_rounds: 1
  messages: neighbours
  precision: auto
