name: ur5_failure
model: !ModelFile
  file: package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
  package_map:
    example-robot-data: pip:example-robot-data
  passive_joints: []
  base_frame: ''
  end_effector_frame: tool0
  end_effector_point: [0.0, 0.0, 0.0]
  axes: xyz
  gravity: [0.0, 0.0, -9.81]
  actuators: file
  locked_joints: {}
  task: pointing
  tool_axis: [0.0, 0.0, 1.0]
  mass_scale: {}
  payload:
    frame: tool0
    mass: 2.0
    center_of_mass: [0.08, 0.0, 0.05]
    inertia: []
path:
  start: [0.45, -0.15, 0.35]
  end: [0.45, 0.15, 0.55]
  t_final: 4.0
  orientation:
    start_rpy_deg: [0.0, 90.0, 0.0]
    end_rpy_deg: []
hold_time: 0.0
initial:
  q0: []
  v0: []
  rule: ik
  seed: [-0.554, -1.61, 1.82, -1.78, -1.571, 0.0]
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
  period: 0.002
controller_model: null
simulator:
  integration_scheme: runge_kutta3
  accuracy: 1.0e-05
  max_step_size: 0.0026
  use_error_control: true
  log_period: 0.01
  max_wall_seconds: 600.0
  stall_seconds: 60.0
certify: skip
failure:
  actuator: wrist_3_motor
  time: 2.0
  mode: free_swinging
  detection: observer
  observer_gain: 200.0
  threshold: 0.05
  told_delay: 0.0
  check_period: 0.001
  brake_stiffness: 10000.0
  brake_damping: 100.0
  variant: switch
  threshold_rating_fraction: 0.0005
  threshold_load_fraction: 0.25
  threshold_noise_sigmas: 5.0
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
  position_std: [1.0e-05]
  velocity_std: [0.0001]
  delay: false
  seed: 2
