# Leave one real grass run out (six folds, warthog-grass-cv.yaml's runs, windows, settings and
# baselines), training the networks on simulated and real windows together: the 72 simulated
# drives of the calibrated twin of this grass (data.extra_train) join the training of every fold
# as half of its networks' training windows (data.extra_share: 0.5; max_train_windows 12000, so
# each fold keeps all its real windows, at most 5,753, and gets as many simulated ones). They
# are never a fold, never validate and are never tested; the scalers, the baselines and the OOD
# fit are the real windows' alone, so those rows are warthog-grass-cv.yaml's. Every fold starts
# from the networks pretrained on the same drives (init_checkpoint). Paths relative to this file:
#   ssmr campaign configs/campaign/training-warthog-twin.yaml
#   ssmr train configs/train/warthog-twin-grass.yaml
#   ssmr train configs/train/warthog-grass-cv-joint.yaml
#     (-> runs/models/warthog-grass-cv-joint.csv)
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
  extra_train:                  # the twin's drives: in every fold's training, never a fold
    - ../../runs/training-warthog-twin/*-warthog-grass-s*
  extra_share: 0.5              # half of the networks' training windows simulated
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
max_train_windows: 12000        # all real windows of a fold (<= 5,753) and as many simulated
slip_batch_size: 64             # Table 1
skid_batch_size: 128            # Table 1
seed: 0
threads: 1
init_checkpoint: ../../runs/models/warthog-twin-grass.pt   # pretrained on the calibrated twin
out:
  metrics_csv: ../../runs/models/warthog-grass-cv-joint.csv
