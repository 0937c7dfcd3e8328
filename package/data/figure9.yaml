# Figure 9 of Shin & Lee: Dynamic control results when G(q) != 0 and the desired trajectory is the straight line motion.
# The paper's line (README, "The paper's choices", items 2-3), Table I arm (item 1), joint 3 passive,
# vertical plane (item 5); the tip starts on the path with the passive link hanging (item 4).
# Run it: freeswing run package/data/figure9.yaml
name: figure9
model:
  lengths: [1.0, 1.0, 1.0]
  masses: [1.0, 1.0, 1.0]
  passive_joints: [3]
  plane: vertical
  damping: 0.0
path:
  start: [0.5, -0.5]
  end: [-0.5, 0.5]
  t_final: 5.0
hold_time: 0.0
initial:
  q0: []
  v0: []
  rule: auto
  seed: []
  passive_angle_deg: -90.0
  tip_offset: []
controller:
  kp: [1000.0]
  kd: [63.245553203367585]
  singularity_threshold: 1.0e-07
  damping: 0.0
  torque_limits: []
controller_model: null
simulator:
  integration_scheme: runge_kutta5
  accuracy: 1.0e-05
  max_step_size: 0.0026
  use_error_control: true
  log_period: 0.01
  max_wall_seconds: 600.0
certify: refuse
