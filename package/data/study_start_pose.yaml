# Study: how the start pose changes a run (README, "Sweeps"). The paper does not say how the arm
# starts (README, "The paper's choices", item 4); the hanging rule puts the tip on the path's start
# with the passive link pointing at initial.passive_angle_deg (-90 hangs it, 90 holds it up), and the
# two active links close the chain elbow-up. The Table I arm, joint 3 passive, the paper's line.
# Vary the angle, the plane and the path (the paper's line and circle):
#   freeswing sweep package/data/study_start_pose.yaml --vary initial.passive_angle_deg=0:350:36 \
#     --vary model.plane=horizontal,vertical --vary 'path=!LinePath {},!CirclePath {}' \
#     --metric max_abs_torque_Nm,q1_max_travel_turns,min_singularity_measure --out out/study_start_pose
name: study_start_pose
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
certify: refuse
