name: figure7
model:
  lengths: [1.0, 1.0, 1.0]
  masses: [1.0, 1.0, 1.0]
  passive_joints: [3]
  plane: horizontal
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
  null_space_damping: 0.0
  stop_at_singularity: true
  posture_frequency: 5.0
  posture_damping_ratio: 1.0
  posture: []
  period: 0.0
controller_model: null
simulator:
  integration_scheme: runge_kutta5
  accuracy: 1.0e-05
  max_step_size: 0.0026
  use_error_control: true
  log_period: 0.01
  max_wall_seconds: 600.0
  stall_seconds: 60.0
certify: refuse
guard:
  relative_measure: 1.0e-07
  max_abs_torque_Nm: 1000000.0
  max_abs_joint_rate_rad_per_s: 1000.0
hold:
  mode: hold
  max_tip_excursion_m: 0.05
  rest_tolerance_rad_per_s: 0.001
  damping_ratio: 0.7
  shake_frequency_hz: 3.0
saturation: torque_limits
sensing:
  position_std: []
  velocity_std: []
  delay: false
  seed: 0
