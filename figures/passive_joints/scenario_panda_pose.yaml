name: panda_pose
model: !ModelFile
  file: package://example-robot-data/robots/panda_description/urdf/panda.urdf
  package_map:
    example-robot-data: pip:example-robot-data
  passive_joints: [panda_joint1]
  base_frame: panda_link0
  end_effector_frame: panda_hand_tcp
  end_effector_point: [0.0, 0.0, 0.0]
  axes: xyz
  gravity: [0.0, 0.0, -9.81]
  actuators: from_limits
  locked_joints:
    panda_finger_joint1: 0.02
    panda_finger_joint2: 0.02
  task: pose
  tool_axis: [0.0, 0.0, 1.0]
  mass_scale: {}
path:
  start: [0.3, 0.0, 0.55]
  end: [0.5, 0.0, 0.4]
  t_final: 3.0
  orientation:
    start_rpy_deg: [180.0, 0.0, 0.0]
    end_rpy_deg: [180.0, 0.0, 25.0]
hold_time: 0.0
initial:
  q0: []
  v0: []
  rule: ik
  seed: [0.0, -0.75, 0.0, -2.168, 0.0, 1.418, 0.785]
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
  max_step_size: 0.0025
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
saturation: ratings
sensing:
  position_std: []
  velocity_std: []
  delay: false
  seed: 0
