# Study: how much model error the exact cancellation tolerates (README, "Sweeps"). The controller
# believes controller_model, the simulated arm is model (Table I, joint 3 passive, vertical plane,
# the paper's line); vary the passive link's mass and length in the controller's model by -30..+30 %.
# The motors are rated 1000 N m (2.5 times the exact model's peak of 408 N m): a run whose wrong
# model makes it diverge saturates instead of spinning up for minutes of integrator time.
#   freeswing sweep package/data/study_model_error.yaml --vary 'controller_model.masses[2]=0.7:1.3:13' \
#     --vary 'controller_model.lengths[2]=0.7:1.3:13' --metric max_tracking_error_m,max_abs_torque_Nm \
#     --out out/study_model_error
name: study_model_error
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
  torque_limits: [1000.0]
controller_model:
  lengths: [1.0, 1.0, 1.0]
  masses: [1.0, 1.0, 1.0]
  passive_joints: [3]
  plane: vertical
  damping: 0.0
simulator:
  integration_scheme: runge_kutta3
  accuracy: 2.0e-05
  max_step_size: 0.1
  use_error_control: true
  log_period: 0.01
certify: refuse
