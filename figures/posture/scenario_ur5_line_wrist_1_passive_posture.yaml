name: ur5_line_wrist_1_passive_posture
model: !ModelFile
  file: package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
  package_map:
    example-robot-data: pip:example-robot-data
  passive_joints: [wrist_1_joint]
  base_frame: ''
  end_effector_frame: tool0
  end_effector_point: [0.0, 0.0, 0.0]
  axes: xyz
  gravity: [0.0, 0.0, -9.81]
  actuators: file
  locked_joints: {}
  task: position
  tool_axis: [0.0, 0.0, 1.0]
  mass_scale: {}
path:
  start: [0.487, 0.109, 0.432]
  end: [0.387, 0.209, 0.482]
  t_final: 4.0
hold_time: 0.0
initial:
  q0: []
  v0: []
  rule: ik
  seed: [0.0, -1.57, 1.57, -1.57, -1.57, 0.0]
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
