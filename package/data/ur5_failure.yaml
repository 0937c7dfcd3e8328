# A UR5 (example-robot-data; pip install 'freeswing[robots]') loses its last wrist motor at
# t = 2 s while it points a tool along a line: `freeswing failure ur5_failure`.
#
# The task is pointing (m = 5): tool0's position on a 0.36 m line and its z axis held
# horizontal, along +x; the spin about that axis is free. Before the failure all six motors
# run it (r = 6 > m, the posture term holds the self-motion); after it five remain: r = m.
# The tool is a 2 kg body whose centre of mass sits 8 cm off the wrist_3 axis (payload):
# wrist_3 carries its weight, 1.6 N m, until its motor fails; then the tool swings freely
# about the tool axis, a pendulum, while the five motors keep the tool's point and axis on
# the path. wrist_3 is the UR5's one wrist joint whose loss keeps the paper's conditions on
# a pointing task (tool0 lies on its axis and points along it); without a tool its motor
# carries about 1e-4 N m, so its failure would change nothing and no observer could see it.
#
# The loop runs at a UR e-series arm's 500 Hz on noisy joint states (sensing).
name: ur5_failure
model: !ModelFile
  file: package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
  package_map:
    example-robot-data: pip:example-robot-data
  end_effector_frame: tool0
  axes: xyz
  task: pointing
  payload: {frame: tool0, mass: 2.0, center_of_mass: [0.08, 0.0, 0.05]}
path:
  start: [0.45, -0.15, 0.35]
  end: [0.45, 0.15, 0.55]
  t_final: 4.0
  orientation: {start_rpy_deg: [0.0, 90.0, 0.0]}
initial:
  rule: ik
  seed: [-0.554, -1.610, 1.820, -1.780, -1.571, 0.0]
controller:
  posture_frequency: 5.0
  period: 0.002
simulator:
  integration_scheme: runge_kutta3
sensing:
  position_std: [1.0e-5]
  velocity_std: [1.0e-4]
  seed: 2
failure: !FailureSpec
  actuator: wrist_3_motor
  time: 2.0
certify: skip
