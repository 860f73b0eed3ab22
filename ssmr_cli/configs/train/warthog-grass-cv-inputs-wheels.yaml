# warthog-grass-cv.yaml (leave one real grass run out, six folds) with the inputs beyond the
# paper's (inputs: paper+wheels: also the no-slip velocity of the measured wheel speeds, for
# the networks and the baselines alike), every fold fine-tuned from the networks pretrained
# with those inputs on the stand-in's simulated drives (warthog-sim-grass-inputs-wheels.yaml);
# otherwise warthog-grass-cv-twin.yaml. Paths relative to this file:
#   ssmr campaign configs/campaign/training-warthog-grass.yaml
#   ssmr train configs/train/warthog-sim-grass-inputs-wheels.yaml
#   ssmr train configs/train/warthog-grass-cv-inputs-wheels.yaml
#       (-> runs/models/warthog-grass-cv-inputs-wheels.csv)
robot: warthog                  # profile in ssmr_cli/model/geometry.py (r 0.3 m, track 1.08 m)
cross_validation: leave-one-run-out
data:
  imports:                      # DRIVE CSVs resampled to 10 Hz run folders first
    - {csv: ../../data/drive-warthog/grass_2024_7_18_16h59s20.csv.gz, out: ../../runs/imported/warthog/grass_2024_7_18_16h59s20,
       terrain: grass, label_window_s: 2.0}
    - {csv: ../../data/drive-warthog/grass_2024_7_29_14h46s15.csv.gz, out: ../../runs/imported/warthog/grass_2024_7_29_14h46s15,
       terrain: grass, label_window_s: 2.0}
    - {csv: ../../data/drive-warthog/grass_2024_7_29_14h4s53.csv.gz, out: ../../runs/imported/warthog/grass_2024_7_29_14h4s53,
       terrain: grass, label_window_s: 2.0}
    - {csv: ../../data/drive-warthog/grass_2024_7_29_14h8s51.csv.gz, out: ../../runs/imported/warthog/grass_2024_7_29_14h8s51,
       terrain: grass, label_window_s: 2.0}
    - {csv: ../../data/drive-warthog/grass_2024_8_8_15h56s39.csv.gz, out: ../../runs/imported/warthog/grass_2024_8_8_15h56s39,
       terrain: grass, label_window_s: 2.0}
    - {csv: ../../data/drive-warthog/grass_2024_8_8_16h19s23.csv.gz, out: ../../runs/imported/warthog/grass_2024_8_8_16h19s23,
       terrain: grass, label_window_s: 2.0}
  train:
    - ../../runs/imported/warthog/grass_*
  val_tail_fraction: 0.2
window: 50                      # samples (5 s at 10 Hz)
rate_hz: 10.0
period_s: 0.2
min_wheel_speed_mps: 0.05
slip_min_speed_mps: 0.2         # no slip label below this no-slip speed |v_Ix| (Eq. 11)
max_abs_slip: 1.0
slip_f1_threshold: 0.2
epochs: 15
patience: 4
learning_rate: 0.001
loss: l1                        # the tables' MAE; the slip labels are heavy-tailed
baselines: [constants, ridge, gbm-l1]
max_train_windows: 6000
slip_batch_size: 64             # Table 1
skid_batch_size: 128            # Table 1
seed: 0
threads: 1
init_checkpoint: ../../runs/models/warthog-sim-grass-inputs-wheels.pt   # pretrained, same inputs
inputs: paper+wheels            # beyond the paper: + v_wheel_mps, w_wheel_radps
out:
  metrics_csv: ../../runs/models/warthog-grass-cv-inputs-wheels.csv
