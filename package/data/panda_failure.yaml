# A Franka Panda (example-robot-data; pip install 'freeswing[robots]') loses the motor of
# its base joint at t = 2 s, mid-task: `freeswing failure panda_failure`.
#
# The task is a 6-D pose (m = 6): the hand's TCP along four waypoints while the hand turns
# 25 degrees about the vertical. Before the failure all seven motors run it (r = 7 > m, the
# posture term holds the self-motion); after it six remain: r = m, the paper's square case.
# The failed joint is panda_joint1 because it is the Panda's one joint whose loss keeps the
# paper's conditions on this task (det(D D^T) far from 0, every motor within its rating;
# joints 2-7 lose rank or blow up: README, "A motor fails on a real arm"). Its axis is
# vertical, so gravity never loads it: its motor works only when the arm's angular momentum
# about the vertical changes. The motor fails near the end of the fast sideways move, while
# it brakes that turn with 0.5 N m: enough torque for the observer to see it go, and so
# little momentum left that the free joint does not run away afterwards.
#
# The loop runs at the Panda's 1 kHz on noisy joint states (sensing); the observer's
# thresholds scale with each motor's rating and load (failure: threshold_*).
name: panda_failure
model: !ModelFile
  file: package://example-robot-data/robots/panda_description/urdf/panda.urdf
  package_map:
    example-robot-data: pip:example-robot-data
  base_frame: panda_link0
  actuators: from_limits
  locked_joints: {panda_finger_joint1: 0.02, panda_finger_joint2: 0.02}
  end_effector_frame: panda_hand_tcp
  axes: xyz
  task: pose
path: !WaypointsPath
  points: [[0.35, -0.10, 0.55], [0.50, -0.10, 0.42], [0.50, 0.10, 0.42], [0.25, 0.05, 0.60]]
  t_final: 3.602
  orientation: {start_rpy_deg: [180.0, 0.0, 0.0], end_rpy_deg: [180.0, 0.0, 25.0]}
hold_time: 0.4
initial:
  rule: ik
  seed: [0.0, -0.750, 0.0, -2.168, 0.0, 1.418, 0.785]
controller:
  posture_frequency: 5.0
  period: 0.001
simulator:
  integration_scheme: runge_kutta3
sensing:
  position_std: [1.0e-5]
  velocity_std: [1.0e-4]
  seed: 1
failure: !FailureSpec
  actuator: panda_joint1_motor
  time: 2.0
certify: skip
