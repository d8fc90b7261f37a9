env:
  disturbance:
    impulse_range:
    - 1.0
    - 3.0
    random_direction: true
    step_range:
    - 10
    - 100
  failure:
    random_actuator: true
    step_range:
    - 0
    - 100
  physics: {}
  task:
    hold_steps: 50
    success: hold
    target_mode: sampled
    target_phi:
    - 0.0
    - 6.283185307179586
    target_theta:
    - 0.3
    - 1.5
