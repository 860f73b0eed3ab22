"""Fixtures: an untrained checkpoint with a non-trivial scaler (fast to build)."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml

from ssmr_cli.estimation.checkpoint import Checkpoint, robot_geometry
from ssmr_cli.estimation.confidence import WindowDensity
from ssmr_cli.estimation.dataset import Scaler
from ssmr_cli.estimation.networks import SkidNet, SlipNet
from ssmr_cli.model.geometry import PIONEER_3AT

torch.set_num_threads(1)


def in_distribution(skid: Scaler, n: int, window: int, seed: int,
                    shake: float = 1.0) -> np.ndarray:
    """``n`` raw windows of the features the skid scaler describes: each channel at its mean
    plus a slow wander and ``shake`` times unit noise (in its std)."""
    rng = np.random.default_rng(seed)
    mean, std = np.asarray(skid.x_mean), np.asarray(skid.x_std)
    level = rng.normal(scale=0.5, size=(n, 1, len(mean)))
    noise = rng.normal(scale=0.3 * shake, size=(n, window, len(mean)))
    return mean + std * (level + noise)


def make_checkpoint(window: int = 50, period: int = 2, seed: int = 0,
                    confidence: bool = False) -> Checkpoint:
    """Untrained models with random scalers; ``confidence``: with an OOD fit on
    :func:`in_distribution` windows."""
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)

    def scaler(n: int) -> Scaler:
        return Scaler(tuple(rng.normal(size=n)), tuple(rng.uniform(0.5, 2.0, size=n)),
                      0.1, 0.3)

    slip_scaler, skid_scaler = scaler(10), scaler(11)
    conf = None
    if confidence:
        conf = WindowDensity.fit(in_distribution(skid_scaler, 600, window, seed),
                                 in_distribution(skid_scaler, 300, window, seed + 1),
                                 skid_scaler.x_mean, skid_scaler.x_std, seed)
    return Checkpoint(slip_scaler, skid_scaler, robot_geometry(PIONEER_3AT), 10.0, window,
                      period, "0" * 64, confidence=conf, slip=SlipNet().eval(),
                      skid=SkidNet().eval())


def tiny_train_config(tmp_path: Path, **extra: object) -> Path:
    """Two training runs (their tails validate) and one test run of synthetic logs, and a
    training config beside them (``train.yaml``, ``extra`` merged into it)."""
    from .synth import synth_log, write_run

    for i, name in enumerate(["grass-a", "grass-b", "test-a"]):
        write_run(tmp_path / "runs" / name, synth_log(150, seed=i))
    cfg = {"data": {"train": ["runs/grass-*"], "test": ["runs/test-*"]},
           "window": 20, "epochs": 2, "max_train_windows": 64, "baselines": ["constants"],
           "out": {"checkpoint": "m.pt", "metrics_csv": "m.csv"}, **extra}
    path = tmp_path / "train.yaml"
    path.write_text(yaml.safe_dump(cfg), encoding="utf-8")
    return path


@pytest.fixture
def checkpoint() -> Checkpoint:
    return make_checkpoint()


def learned_drive_imports(folder: Path, estimator: str) -> tuple[set[str], Path]:
    """`ssmr drive` of a short learned SMC-SS circle on simulated grass in ``folder`` under
    ``python -X importtime``, ``estimator`` the YAML flow mapping of its
    ``controller.estimator``: the modules the drive imported, and its run folder."""
    drive = folder / "short.yaml"
    drive.write_text(textwrap.dedent(f"""
        manoeuvre: {{kind: circular, duration_s: 8, v0_mps: 0.2, w0_radps: 0.2}}
        controller: {{kind: smc-ss, estimator: {estimator}}}
        robot: {{url: "sim://grass?seed=1", profile: pioneer-3at, pose_source: truth}}
        output_dir: runs
    """))
    out = subprocess.run([sys.executable, "-X", "importtime", "-m", "ssmr_cli.cli.main",
                          "drive", str(drive)], capture_output=True, text=True, timeout=300,
                         cwd=folder, env={**os.environ, "COLUMNS": "200"})
    assert out.returncode == 0, out.stderr[-2000:]
    imported = {line.rsplit("|", 1)[-1].strip() for line in out.stderr.splitlines()
                if line.startswith("import time:")}
    (run,) = (folder / "runs").iterdir()
    return imported, run
