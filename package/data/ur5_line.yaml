# A 6-axis industrial arm, the UR5 of the example-robot-data package (pip install
# 'freeswing[robots]'), with its wrist_1 motor failed: the joint swings freely and the
# five remaining motors keep tool0 (m = 3, r = 5 > m: the pseudoinverse case) on
# a straight line of 0.15 m in 4 s. The null-space posture term (posture_frequency, rad/s: a
# scenario's default) holds the self-motion the minimum-norm law leaves free at the
# start's posture, without changing the tip's acceleration.
name: ur5_line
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
  posture_frequency: 5.0
  posture_damping_ratio: 1.0
controller_model: null
simulator:
  integration_scheme: runge_kutta5
  accuracy: 1.0e-05
  max_step_size: 0.0026
  use_error_control: true
  log_period: 0.01
  max_wall_seconds: 600.0
certify: refuse
