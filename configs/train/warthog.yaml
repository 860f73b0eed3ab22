# Train both estimators on the real Warthog runs on grass (shared/data/drive-warthog-grass):
# train on the 16h19 run (190 s of driving; its last 20 %, cut in time, for early stopping),
# test on the 15h56 run (63 s of driving). Run from the repository root:
#   ssmr train configs/train/warthog.yaml
robot: warthog                  # profile in ssmr_cli/model/geometry.py (r 0.3 m, track 1.08 m)
data:
  imports:                      # DRIVE-layout CSVs resampled to run folders first
    - csv: ../shared/data/drive-warthog-grass/grass_2024-08-08_15h56.csv
      out: runs/imported/warthog-grass-15h56
    - csv: ../shared/data/drive-warthog-grass/grass_2024-08-08_16h19.csv
      out: runs/imported/warthog-grass-16h19
  train: [runs/imported/warthog-grass-16h19]
  test: [runs/imported/warthog-grass-15h56]
  val_tail_fraction: 0.2        # no val runs: the last 20 % of each training run validates
window: 50                      # samples (5 s at 10 Hz)
rate_hz: 10.0                   # one sample per 100 ms cycle
period_s: 0.2                   # an estimate every 0.2 s (5 Hz, Fig. 16)
min_wheel_speed_mps: 0.05       # rows with the faster wheel slower than this get no label
slip_min_speed_mps: 0.2         # no slip label below this no-slip speed |v_Ix| (Eq. 11)
max_abs_slip: 1.0               # slip labels beyond +-100 % are dropped
slip_f1_threshold: 0.2          # F1 classes: s_v >= 0.2 is high slip
epochs: 30
patience: 5
learning_rate: 0.001
loss: huber                     # the slip labels here are heavy-tailed (val MAE 13.4 % vs 14.5 % with mse)
slip_batch_size: 64             # Table 1
skid_batch_size: 128            # Table 1
seed: 0
threads: 1
out:
  checkpoint: runs/models/warthog-grass.pt
  metrics_csv: runs/models/warthog-grass-metrics.csv
