# ssmr drive configs/sim/drive-odometry.yaml, against a MobileSim-compatible server on
# 127.0.0.1:8101 (MobileSim, AMRISim, or: ssmr sim configs/sim/mobilesim.yaml).
manoeuvre:
  kind: straight
  duration_s: 30
  v0_mps: 0.3
controller:
  kind: smc
robot:
  url: socket://127.0.0.1:8101
  pose_source: odometry  # the robot's wheel odometry from the SIPs
