# Drake's own Acrobot (examples/acrobot/Acrobot.urdf): the shoulder has no
# transmission, so it swings freely; the elbow motor raises the hand's height z
# (m = 1) along a quintic from -2.9 m to -2.0 m. The start comes from inverse
# kinematics with the shoulder at rest under gravity.
name: acrobot_rise
model: !ModelFile
  file: package://drake/examples/acrobot/Acrobot.urdf
  package_map: {}
  passive_joints: [shoulder]
  base_frame: ''
  end_effector_frame: hand
  end_effector_point: [0.0, 0.0, 0.0]
  axes: z
  gravity: [0.0, 0.0, -9.81]
path:
  start: [-2.9]
  end: [-2.0]
  t_final: 5.0
hold_time: 0.0
initial:
  q0: []
  v0: []
  rule: ik
  seed: [0.1, 0.3]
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
