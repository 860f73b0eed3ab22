# warthog-grass-cv.yaml (leave one real grass run out, six folds) with a deep ensemble whose
# members start from DIFFERENT pretrained networks: four members per model, member k
# fine-tuned from entry k of init_checkpoint (training seed k): the calibrated twin's
# pretraining with seeds 0 and 1, the stand-in's with seeds 0 and 1, interleaved so that
# members 0 and 1 are trained exactly as member 0 of warthog-grass-cv-calibrated-ensemble.yaml
# and member 1 of warthog-grass-cv-twin-ensemble.yaml. The metrics CSV also has each member's
# own rows (predictor network-member-0 ... -3). Paths relative to this file; from the
# repository root:
#   ssmr campaign configs/campaign/training-warthog-twin.yaml
#   ssmr train configs/train/warthog-twin-grass.yaml
#   ssmr train configs/train/warthog-twin-grass.yaml --seed 1 --checkpoint runs/models/warthog-twin-grass-s1.pt --metrics-csv runs/models/warthog-twin-grass-s1-metrics.csv
#   ssmr campaign configs/campaign/training-warthog-grass.yaml
#   ssmr train configs/train/warthog-sim-grass.yaml
#   ssmr train configs/train/warthog-sim-grass.yaml --seed 1 --checkpoint runs/models/warthog-sim-grass-s1.pt --metrics-csv runs/models/warthog-sim-grass-s1-metrics.csv
#   ssmr train configs/train/warthog-grass-cv-diverse-ensemble.yaml
#     (-> runs/models/warthog-grass-cv-diverse-ensemble.csv)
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
init_checkpoint:                # member k starts from entry k (as many as members)
  - ../../runs/models/warthog-twin-grass.pt      # the calibrated twin, pretraining seed 0
  - ../../runs/models/warthog-sim-grass.pt       # the stand-in (preset grass), seed 0
  - ../../runs/models/warthog-twin-grass-s1.pt   # the calibrated twin, seed 1
  - ../../runs/models/warthog-sim-grass-s1.pt    # the stand-in, seed 1
members: 4                      # networks per model, averaged
out:
  metrics_csv: ../../runs/models/warthog-grass-cv-diverse-ensemble.csv
