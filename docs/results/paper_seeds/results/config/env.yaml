env:
  disturbance: {}
  failure: {}
  physics: {}
  task: {}
