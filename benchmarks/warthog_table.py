"""The README's real-data table from the summaries the Warthog training configs write.

After (from the repository root)::

    ssmr train configs/train/warthog-grass-cv.yaml
    ssmr train configs/train/warthog-asphalt-cv.yaml
    ssmr train configs/train/warthog.yaml                    # grass -> asphalt, the shipped model
    ssmr train configs/train/warthog-asphalt-to-grass.yaml

run ``python benchmarks/warthog_table.py`` to print one Markdown table per model (slip, skid):
one row per predictor, one column per evaluation, each cell the mean ± sample standard
deviation over the folds (or test runs) and, for the MAE, on how many of them the predictor
is below the training-mean constant. Then, from ``warthog-metrics-seeds-summary.csv``
(``configs/train/warthog.yaml`` trains with ``seeds: [0, 1, 2]``), the shipped model's test
metrics as mean ± sample standard deviation over the training seeds, per test run and over
both (``all``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd

MODELS = Path(__file__).resolve().parents[1] / "runs" / "models"
EVALUATIONS = (
    ("grass, leave one run out (6 folds)", "warthog-grass-cv-summary.csv"),
    ("asphalt, leave one run out (2 folds)", "warthog-asphalt-cv-summary.csv"),
    ("train grass, test asphalt (2 runs)", "warthog-metrics-summary.csv"),
    ("train asphalt, test grass (6 runs)", "warthog-asphalt-to-grass-summary.csv"),
)
PREDICTORS = ("network", "gbm-l1", "ridge", "train-mean", "train-median", "test-mean")
NAMES = {"network": "deep model (Table 1, L1 loss)", "gbm-l1": "boosted trees (L1)",
         "ridge": "ridge", "train-mean": "constant: training mean",
         "train-median": "constant: training median", "test-mean": "constant: test mean"}


def cell(row: pd.Series, metric: str, count: str | None) -> str:
    text = f"{row[f'{metric}_mean']:.2f} ± {row[f'{metric}_std']:.2f}"
    if count is not None and "mae_below_train_mean" in row and row["predictor"] != "train-mean":
        text += f" ({int(row['mae_below_train_mean'])}/{int(row[count])})"
    return text


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", type=Path, default=MODELS, help="folder of the summaries")
    args = ap.parse_args()
    frames = {}
    for title, name in EVALUATIONS:
        path = args.models / name
        if path.is_file():
            frames[title] = pd.read_csv(path)
        else:
            print(f"(missing {path}: run its config first)")
    for model, metric, unit in (("slip", "mae", "pp"), ("skid", "mae", "mm/s"),
                                ("skid", "accuracy_pct", "%")):
        label = "direction accuracy" if metric == "accuracy_pct" else "MAE"
        print(f"\n{model} {label} ({unit}), mean ± sd"
              + (" (folds/runs below the training mean)" if metric == "mae" else ""))
        print("| predictor | " + " | ".join(frames) + " |")
        print("|---|" + "---|" * len(frames))
        for p in PREDICTORS:
            cells = []
            for frame in frames.values():
                sel = frame[(frame["model"] == model) & (frame["predictor"] == p)]
                if sel.empty:
                    cells.append("–")
                    continue
                row = sel.iloc[0]
                count = "folds" if "folds" in frame.columns else "runs"
                cells.append(cell(row, metric, count if metric == "mae" else None))
            print(f"| {NAMES[p]} | " + " | ".join(cells) + " |")
    seeds_table(args.models / "warthog-metrics-seeds-summary.csv")


#: (model, metric column, heading) of the seeds table
SEED_COLUMNS = (("slip", "mae", "slip MAE (pp)"), ("slip", "f1_pct", "slip F1 (%)"),
                ("skid", "mae", "skid MAE (mm/s)"), ("skid", "accuracy_pct", "skid direction (%)"))


def seeds_table(path: Path) -> None:
    """The shipped grass -> asphalt model's test metrics over its training seeds."""
    if not path.is_file():
        print(f"\n(missing {path}: run configs/train/warthog.yaml first)")
        return
    frame = pd.read_csv(path)
    test = frame[(frame["split"] == "test") & (frame["predictor"].isin(["network", "gbm-l1"]))]
    seeds = int(test["seeds"].max())
    print(f"\ntrain grass, test asphalt: mean ± sd over {seeds} training seeds")
    print("| predictor | test run | " + " | ".join(h for _, _, h in SEED_COLUMNS) + " |")
    print("|---|---|" + "---|" * len(SEED_COLUMNS))
    for predictor in ("network", "gbm-l1"):
        of_p = test[test["predictor"] == predictor]
        for run in dict.fromkeys(of_p["run"]):
            cells = []
            for model, metric, _ in SEED_COLUMNS:
                row = of_p[(of_p["model"] == model) & (of_p["run"] == run)].iloc[0]
                cells.append(f"{row[f'{metric}_mean']:.2f} ± {row[f'{metric}_std']:.2f}")
            print(f"| {NAMES[predictor]} | {run} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
