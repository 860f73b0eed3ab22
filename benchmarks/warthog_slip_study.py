"""Why does the slip model not beat a constant on the real Warthog runs? A fast study.

Leave-one-run-out over the six grass runs of ``data/drive-warthog`` with non-deep predictors
only (seconds, not the hour a deep sweep takes), for each choice of label window, import
rate and loss: the constants (training mean, training median, the test run's own mean) and
ridge / gradient boosting on the window features of :mod:`ssmr_cli.estimation.baselines`,
all on the same test windows. Run from the repository root::

    python benchmarks/warthog_slip_study.py [--label-windows 1 2] [--rates 10 5]

Prints one line per (label window, rate, predictor): slip MAE (percentage points) mean and
standard deviation over the folds and the number of folds it beats the training mean on.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from ssmr_cli.estimation.baselines import fit_baseline, window_summary
from ssmr_cli.estimation.dataset import build_windows, load_run_rows
from ssmr_cli.estimation.features import SKID_FEATURES, SLIP_FEATURES
from ssmr_cli.interchange.warthog import import_drive_csv
from ssmr_cli.model.geometry import WARTHOG

DATA = Path(__file__).resolve().parents[1] / "data" / "drive-warthog"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--label-windows", type=float, nargs="+", default=[1.0, 2.0])
    ap.add_argument("--rates", type=float, nargs="+", default=[10.0])
    ap.add_argument("--window-s", type=float, default=5.0)
    ap.add_argument("--terrain", default="grass")
    ap.add_argument("--target", default="s_v", choices=["s_v", "sigma_v_mps"])
    args = ap.parse_args()
    csvs = sorted(DATA.glob(f"{args.terrain}_*.csv.gz"))
    n_feat = len(SLIP_FEATURES) if args.target == "s_v" else len(SKID_FEATURES)
    scale = 100.0 if args.target == "s_v" else 1000.0
    with tempfile.TemporaryDirectory() as tmp:
        for lw in args.label_windows:
            for rate in args.rates:
                window = round(args.window_s * rate)
                rows = []
                for csv in csvs:
                    out = Path(tmp) / f"{csv.name}-{lw}-{rate}"
                    import_drive_csv(csv, out, WARTHOG, rate, label_window_s=lw)
                    rows.append(load_run_rows(out, WARTHOG, rate, 0.05, 1.0, 0.2))
                sets = [build_windows([r], args.target, n_feat, window, rate,
                                      max(1, round(0.2 * rate))) for r in rows]
                feats = [window_summary(s.x, rate) for s in sets]
                res: dict[str, list[float]] = {}
                for k in range(len(sets)):
                    tr = [i for i in range(len(sets)) if i != k]
                    x_tr = np.concatenate([feats[i] for i in tr])
                    y_tr = np.concatenate([sets[i].y for i in tr]).astype(float)
                    y_te = sets[k].y.astype(float)
                    preds = {"train-mean": np.full_like(y_te, y_tr.mean()),
                             "train-median": np.full_like(y_te, np.median(y_tr)),
                             "test-mean": np.full_like(y_te, y_te.mean())}
                    for kind in ("ridge", "ridge-l1", "gbm-l1"):
                        model = fit_baseline(kind, x_tr, y_tr, seed=0)
                        preds[kind] = model.predict(feats[k])
                    for name, p in preds.items():
                        res.setdefault(name, []).append(scale * float(np.mean(np.abs(p - y_te))))
                base = np.array(res["train-mean"])
                for name, maes in res.items():
                    m = np.array(maes)
                    print(f"label {lw:g} s, {rate:g} Hz, {name:13s} MAE {m.mean():6.2f} "
                          f"± {m.std(ddof=1):5.2f}  beats train-mean on "
                          f"{int((m < base).sum())}/{len(m)}  folds: "
                          + " ".join(f"{v:.2f}" for v in m))


if __name__ == "__main__":
    main()
