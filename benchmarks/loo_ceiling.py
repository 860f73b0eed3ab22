"""How much of a held-out real run's slip and skid can the inputs explain, given the run itself?

The leave-one-run-out folds of ``configs/train/warthog-grass-cv.yaml`` (the six real DRIVE
Warthog grass runs; the package's per-fold code builds the windows, label filters and
training-window sample: ``ssmr_cli.estimation.train.window_sets``) score a model on a run no
training window came from. This asks what more the same inputs give when the model may also
learn from the held-out run itself, an optimistic ceiling for any model of these inputs:

Each held-out run is cut into ``--blocks`` contiguous blocks of rows. Each block is scored
once, by boosted trees (L1, on the baselines' window summaries: the predictor the deep models
tie with on these folds) trained on

- ``other runs``: the five other runs' training parts (the leave-one-run-out fit; the fold's
  own trees, scored block by block);
- ``other runs + rest of the run``: those and the held-out run's other blocks;
- ``rest of the run``: the held-out run's other blocks alone;

and by the constants ``other runs' mean`` and ``rest of the run's mean``. The rows within
``--gap-s`` of a scored block are left out of its training (no training window or centred
2 s label shares a row with it). The slip of a run changes slowly, so a neighbouring block's
labels tell a model more about a block than any input does: the rows that learn from the
run itself are a ceiling, not an estimate, of what a model of these inputs can reach.

Prints, for slip (pp) and skid (mm/s), each predictor's MAE per held-out run (every window of
the run, the blocks together) and their mean. Run from the repository root (about
``6 x blocks x 3`` tree fits per model; 1.5 min with 4 blocks, 3 min with 8, on 2 cores)::

    python benchmarks/loo_ceiling.py [--csv runs/models/warthog-grass-loo-ceiling.csv]

With ``--deep``, the deep models of the config instead (random start, the config's epochs and
early stopping on the other runs' validation tails), trained on ``other runs`` and on ``other
runs + rest of the run``: ``6 x blocks x 2`` trainings, spread over ``--workers`` processes of
one thread each (12 min for ``--blocks 2`` with 2 workers on a 2-core AMD EPYC)::

    python benchmarks/loo_ceiling.py --deep --blocks 2 [--csv ...]

The runs are imported first if their folders are missing (as ``ssmr train`` does).
"""

from __future__ import annotations

import argparse
import multiprocessing
import time
from pathlib import Path

import numpy as np
import pandas as pd
from loo_probe import SCALE, cv_rows

from ssmr_cli.estimation.baselines import fit_baseline, window_summary
from ssmr_cli.estimation.dataset import RunRows, map_windows, run_rows_piece, split_run_rows
from ssmr_cli.estimation.train import window_sets

TRAINED = ("other runs", "other runs + rest of the run", "rest of the run")


def blocks(run: RunRows, n_blocks: int, gap: int) -> list[tuple[RunRows, list[RunRows]]]:
    """The run's ``n_blocks`` contiguous blocks, each with the run's rows more than ``gap``
    rows away from it (the pieces before and after)."""
    n = len(run)
    edges = np.linspace(0, n, n_blocks + 1).round().astype(int)
    out = []
    for b in range(n_blocks):
        lo, hi = int(edges[b]), int(edges[b + 1])
        rest = [run_rows_piece(run, sl, f"[rest {b} {i}]")
                for i, sl in enumerate((slice(0, max(0, lo - gap)), slice(min(n, hi + gap), n)))
                if sl.stop - sl.start > 0]
        out.append((run_rows_piece(run, slice(lo, hi), f"[block {b}]"), rest))
    return out


def ceiling(n_blocks: int, gap_s: float, seed: int) -> pd.DataFrame:
    cfg, _, rows = cv_rows({"seed": seed})
    gap = round(gap_s * cfg.rate_hz)
    out: list[dict[str, object]] = []
    for k, held_out in enumerate(rows):
        others = [split_run_rows(r, cfg.data.val_tail_fraction)[0]
                  for j, r in enumerate(rows) if j != k]
        for block, rest in blocks(held_out, n_blocks, gap):
            train_of = {"other runs": others, "other runs + rest of the run": others + rest,
                        "rest of the run": rest}
            sets = {name: window_sets(cfg, train, train, [block])
                    for name, train in train_of.items()}
            for model in ("slip", "skid"):
                test = sets["other runs"][model]["test"]
                y = test.y.astype(np.float64)
                if len(y) == 0:
                    continue
                x = map_windows(test, lambda w: window_summary(w, cfg.rate_hz))
                est: dict[str, np.ndarray] = {}
                for name in TRAINED:
                    ws = sets[name][model]["train"]
                    y_train = ws.y.astype(np.float64)
                    x_train = map_windows(ws, lambda w: window_summary(w, cfg.rate_hz))
                    est[name] = fit_baseline("gbm-l1", x_train, y_train, cfg.seed).predict(x)
                    if name != "other runs + rest of the run":
                        mean = "other runs' mean" if name == "other runs" else \
                            "rest of the run's mean"
                        est[mean] = np.full_like(y, float(np.mean(y_train)))
                for predictor, y_hat in est.items():
                    out.extend({"fold": held_out.name, "block": block.name, "model": model,
                                "predictor": predictor, "error": SCALE[model] * e}
                               for e in np.abs(y_hat - y))
        print(f"  fold {k + 1}/{len(rows)} ({held_out.name}) done", flush=True)
    return pd.DataFrame(out)


#: the deep run's settings: the networks and the constants only, one thread per process
DEEP = {"baselines": ["constants"], "threads": 1}


def _deep_task(task: tuple[int, int, str, int, float, int]) -> list[dict[str, object]]:
    """Train the deep models of one (fold, block, training set) and score them on the block:
    the test rows of the metrics table (network and the training-mean constant)."""
    from ssmr_cli.estimation.train import train_estimators

    k, b, name, n_blocks, gap_s, seed = task
    cfg, _, rows = cv_rows({**DEEP, "seed": seed})
    held_out = rows[k]
    pieces = [split_run_rows(r, cfg.data.val_tail_fraction) for j, r in enumerate(rows) if j != k]
    block, rest = blocks(held_out, n_blocks, round(gap_s * cfg.rate_hz))[b]
    train = [p[0] for p in pieces] + (rest if name == TRAINED[1] else [])
    _, metrics, _, _ = train_estimators(cfg, train, [p[1] for p in pieces], [block], "ceiling")
    test = metrics[(metrics["split"] == "test")
                   & metrics["predictor"].isin(["network", "train-mean"])]
    label = {"network": f"networks: {name}", "train-mean": f"{name}' mean"
             if name == TRAINED[0] else f"{name}'s mean"}
    return [{"fold": held_out.name, "block": block.name, "model": r.model,  # mae: pp, mm/s
             "predictor": label[str(r.predictor)], "mae": r.mae, "n_windows": r.n_windows}
            for r in test.itertuples()]


def deep_ceiling(n_blocks: int, gap_s: float, seed: int, workers: int) -> pd.DataFrame:
    _, _, rows = cv_rows({**DEEP, "seed": seed})
    tasks = [(k, b, name, n_blocks, gap_s, seed) for k in range(len(rows))
             for b in range(n_blocks) for name in TRAINED[:2]]
    out: list[dict[str, object]] = []
    with multiprocessing.get_context("spawn").Pool(workers) as pool:
        for i, part in enumerate(pool.imap_unordered(_deep_task, tasks)):
            out += part
            print(f"  {i + 1}/{len(tasks)} trainings done", flush=True)
    return pd.DataFrame(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--csv", type=Path, help="write each fold's, model's and predictor's "
                    "MAE here")
    ap.add_argument("--blocks", type=int, default=4, help="blocks per held-out run")
    ap.add_argument("--gap-s", type=float, default=5.0, help="rows this close to a scored "
                    "block do not train its models (s)")
    ap.add_argument("--seed", type=int, default=0, help="the training seed (window sample, "
                    "trees)")
    ap.add_argument("--deep", action="store_true", help="the deep models instead of the trees")
    ap.add_argument("--workers", type=int, default=2, help="with --deep: trainings at once")
    args = ap.parse_args()
    t0 = time.perf_counter()
    if args.deep:
        per_block = deep_ceiling(args.blocks, args.gap_s, args.seed, args.workers)
        per_block["weighted"] = per_block["mae"] * per_block["n_windows"]
        g = per_block.groupby(["model", "predictor", "fold"], sort=False)[
            ["weighted", "n_windows"]].sum().reset_index()
        g["mae"] = g["weighted"] / g["n_windows"]
        mae = g.drop(columns="weighted")
    else:
        errors = ceiling(args.blocks, args.gap_s, args.seed)
        mae = errors.groupby(["model", "predictor", "fold"], sort=False)["error"].agg(
            ["mean", "size"]).reset_index().rename(columns={"mean": "mae", "size": "n_windows"})
    if args.csv:
        args.csv.parent.mkdir(parents=True, exist_ok=True)
        mae.to_csv(args.csv, index=False, float_format="%.4f")
    folds = sorted(set(mae["fold"]))  # the runs' names sort by date and time
    for model, unit in (("slip", "pp"), ("skid", "mm/s")):
        print(f"\n{model} MAE ({unit}) on each held-out run ({args.blocks} blocks, gap "
              f"{args.gap_s:g} s)")
        print("| trained on | " + " | ".join(f.split("_", 2)[-1] for f in folds) + " | mean |")
        print("|---" * (len(folds) + 2) + "|")
        for predictor, g in mae[mae["model"] == model].groupby("predictor", sort=False):
            v = g.set_index("fold").loc[folds, "mae"]
            print(f"| {predictor} | " + " | ".join(f"{x:.2f}" for x in v)
                  + f" | {v.mean():.2f} |")
    print(f"\n{time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
