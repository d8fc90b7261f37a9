env:
  disturbance: {}
  failure: {}
  observation:
    kind: local
    neighbours: 1
  physics: {}
  task: {}
