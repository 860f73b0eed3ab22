# Pretraining the Warthog's estimators with the inputs beyond the paper's (inputs:
# paper+wheels: the paper's commands and IMU, plus the no-slip velocity of the measured wheel
# speeds) on the simulated drives of warthog-sim-grass.yaml (the stand-in Warthog of
# ../robots/warthog-sim.yaml on the physics model's grass), for fine-tuning on the real DRIVE
# grass runs (warthog-grass-cv-inputs-wheels.yaml). Otherwise warthog-sim-grass.yaml: the
# paper's-input checkpoint cannot start a network with more inputs. Paths relative to this file:
#   ssmr campaign configs/campaign/training-warthog-grass.yaml
#   ssmr train configs/train/warthog-sim-grass-inputs-wheels.yaml
#       (-> runs/models/warthog-sim-grass-inputs-wheels.pt)
robot: warthog
data:
  train: ["../../runs/training-warthog-grass/*-grass-s*"]
  split: {val: 0.15, test: 0.15, seed: 0}
window: 50
rate_hz: 10.0
period_s: 0.2
min_wheel_speed_mps: 0.05
slip_min_speed_mps: 0.2
max_abs_slip: 1.0
slip_f1_threshold: 0.2
epochs: 15
patience: 4
learning_rate: 0.001
loss: l1
baselines: [constants]
max_train_windows: 6000
seed: 0
threads: 1
inputs: paper+wheels           # beyond the paper: + v_wheel_mps, w_wheel_radps
out:
  checkpoint: ../../runs/models/warthog-sim-grass-inputs-wheels.pt
  metrics_csv: ../../runs/models/warthog-sim-grass-inputs-wheels-metrics.csv
