# Leave one terrain out: the runs of configs/campaign/training-terrains.yaml on every terrain
# but sand, for the check that the OOD score rises on sand and the fallback keeps SMC-SS near SMC
# there (configs/campaign/loto-sand.yaml; README, "Estimators across terrains"). Budget: 3,000
# training windows, at most 12 epochs (CPU time).
#   ssmr train configs/train/terrains/pioneer-3at-without-sand.yaml     (not shipped)
robot: pioneer-3at
data:
  train: ["../../../runs/training-terrains/*-grass-s*", "../../../runs/training-terrains/*-gravel-s*", "../../../runs/training-terrains/*-clay-s*", "../../../runs/training-terrains/*-asphalt-s*"]
  split: {val: 0.15, test: 0.15, seed: 0}
window: 50
rate_hz: 10.0
period_s: 0.2
slip_f1_threshold: 0.2
epochs: 12
patience: 4
max_train_windows: 3000
threads: 1
pad_start: true
seed: 0
out:
  checkpoint: ../../../runs/models/pioneer-3at-without-sand.pt
  metrics_csv: ../../../runs/models/pioneer-3at-without-sand-metrics.csv
