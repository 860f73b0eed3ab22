# Evaluate configs/campaign/catch-up-training.yaml: per terrain and variant, SMC-SS's
# improvement of mean dis over SMC (terrain_improvements.csv); v_max_mps=0.5 is the plain
# 0.5 m/s limit (no catching up), v_max_mps=0.7 the catch-up with each deceleration.
#   ssmr evaluate configs/campaign/catch-up-training-evaluate.yaml  (-> runs/catch-up-training-evaluate/)
output: ../../runs/catch-up-training-evaluate
runs: ["../../runs/catch-up-training/*-s*"]
duplicates: newest
group_by: [controller.limits.catch_up.v_max_mps, controller.limits.catch_up.decel_mps2]
baseline: smc v_max_mps=0.5 decel_mps2=0.1
