env:
  disturbance: {}
  failure: {}
  observation:
    kind: local
    neighbours: 0
  physics: {}
  task: {}
