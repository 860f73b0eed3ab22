"""Per-terrain estimator checkpoints against the terrain-general one, open loop, on held-out runs.

For each terrain, the SMC runs of the held-out campaign (``configs/campaign/terrains-heldout.yaml``,
seeds 0-9: their commands depend on no checkpoint, so every model sees the same windows) are cut
into the training's windows (50 samples, every 0.2 s, the run's start padded) and each checkpoint
estimates them; the table gives slip MAE (pp), slip bias (mean estimate - actual, pp), skid MAE
(mm/s) and the mean OOD score per (terrain, checkpoint). The README's "Estimators across
terrains" table comes from this script::

    python benchmarks/terrain_checkpoints.py --runs runs/terrains-heldout \\
        --checkpoint general=ssmr_cli/estimation/checkpoints/pioneer-3at.pt \\
        --per-terrain 'runs/models/pioneer-3at-{terrain}.pt' \\
        --checkpoint without-asphalt=runs/models/pioneer-3at-without-asphalt.pt \\
        --out runs/terrain-checkpoints.csv
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd
import torch

from ssmr_cli.estimation.checkpoint import Checkpoint, load_checkpoint
from ssmr_cli.estimation.dataset import build_windows, load_run_rows, pad_start
from ssmr_cli.estimation.features import SKID_FEATURES, SLIP_FEATURES
from ssmr_cli.estimation.train import predict
from ssmr_cli.model.geometry import PIONEER_3AT

TERRAINS = ("grass", "gravel", "sand", "clay", "asphalt")


def evaluate(ck: Checkpoint, folders: list[Path]) -> dict[str, float]:
    """Open-loop errors of one checkpoint on the windows of ``folders``."""
    rows = [pad_start(load_run_rows(f, PIONEER_3AT, ck.rate_hz, 0.05, 1.0, 0.05), ck.window,
                      ck.rate_hz) for f in folders]
    slip = build_windows(rows, "s_v", len(SLIP_FEATURES), ck.window, ck.rate_hz,
                         ck.period_samples)
    skid = build_windows(rows, "sigma_v_mps", len(SKID_FEATURES), ck.window, ck.rate_hz,
                         ck.period_samples)
    s_hat = predict(ck.slip, ck.slip_scaler, slip.x)
    k_hat = predict(ck.skid, ck.skid_scaler, skid.x)
    ood = ck.confidence.scores(skid.x) if ck.confidence is not None else np.full(1, np.nan)
    return {"windows": len(slip), "slip_mae_pp": 100 * float(np.mean(np.abs(s_hat - slip.y))),
            "slip_bias_pp": 100 * float(np.mean(s_hat - slip.y)),
            "skid_mae_mmps": 1000 * float(np.mean(np.abs(k_hat - skid.y))),
            "ood_score_median": float(np.median(ood))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=Path, required=True, help="the held-out campaign's folder")
    ap.add_argument("--checkpoint", action="append", default=[], metavar="NAME=PATH",
                    help="a checkpoint evaluated on every terrain")
    ap.add_argument("--per-terrain", metavar="PATTERN",
                    help="checkpoints evaluated on their own terrain ({terrain} in the path)")
    ap.add_argument("--out", type=Path, required=True, help="CSV to write")
    args = ap.parse_args()
    torch.set_num_threads(1)
    models = {name: load_checkpoint(path)
              for name, path in (c.split("=", 1) for c in args.checkpoint)}
    rows = []
    for terrain in TERRAINS:
        folders = sorted(p for p in args.runs.glob(f"*-smc-{terrain}-s*") if p.is_dir())
        if not folders:
            continue
        for name, ck in models.items():
            rows.append({"terrain": terrain, "checkpoint": name, **evaluate(ck, folders)})
        if args.per_terrain:
            path = Path(args.per_terrain.format(terrain=terrain))
            if path.is_file():
                rows.append({"terrain": terrain, "checkpoint": f"{terrain} only",
                             **evaluate(load_checkpoint(path), folders)})
    table = pd.DataFrame(rows)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    table.to_csv(args.out, index=False, float_format="%.4f")
    print(table.to_string(index=False, float_format=lambda v: f"{v:.2f}"))


if __name__ == "__main__":
    main()
