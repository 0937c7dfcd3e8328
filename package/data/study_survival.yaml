# Study: survival in the semi-singular region (README, "Sweeps"). For the Table I arm with joint 3
# passive the nonsingular region is the disc r < 1 m about the base (Figure 2); beyond it some
# configuration reaching each point is singular, so the kinematic certificate says "maybe" and
# `certify: record` runs the path anyway. A circle about the base keeps the tip at r = path.radius;
# the forward simulation says whether a start (the passive link at initial.passive_angle_deg)
# survives the full turn, or when det(D D^T) falls to the threshold. Vertical plane.
#   freeswing sweep package/data/study_survival.yaml --vary path.radius=0.5:1.5:21 \
#     --vary initial.passive_angle_deg=0:345:24 --metric sim_seconds --out out/study_survival
name: study_survival
model:
  lengths: [1.0, 1.0, 1.0]
  masses: [1.0, 1.0, 1.0]
  passive_joints: [3]
  plane: vertical
  damping: 0.0
path: !CirclePath
  center: [0.0, 0.0]
  radius: 1.0
  normal: [0.0, 0.0, 1.0]
  start_angle: 0.0
  sweep: 6.283185307179586
  t_final: 5.0
hold_time: 0.0
initial:
  q0: []
  v0: []
  rule: hanging
  seed: []
  passive_angle_deg: -90.0
controller:
  kp: [1000.0]
  kd: [63.245553203367585]
  singularity_threshold: 1.0e-07
  damping: 0.0
  torque_limits: []
controller_model: null
simulator:
  integration_scheme: runge_kutta3
  accuracy: 2.0e-05
  max_step_size: 0.1
  use_error_control: true
  log_period: 0.01
certify: record
