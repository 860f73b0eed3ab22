"""Why the compensated command is held to 0.5 m/s except on its approach (README, Decisions,
"Command limits"): SMC-SS's approach from Eq. 60's initial error on the simulated circle, drive
by drive.

    python benchmarks/circle_approach.py                         # oracle and learned, seeds 0-2
    python benchmarks/circle_approach.py --set controller.limits.v_cmd_max_mps=0.7  # 0.7 throughout
    python benchmarks/circle_approach.py --set controller.limits.approach.v_max_mps=0.5 # 0.5 always

For each seed it drives the circle with SMC and with SMC-SS (the paper's law: ``fallback:
false``; the truth pose) and prints the body's speed when the tracked point first comes within
5 cm of the reference, the error's next peak within 4 s, and the mean dis of the whole run and
from 5 s on; then the improvement of mean dis over SMC on the three manoeuvres (the means over
the seeds). ``--set KEY=VALUE`` (repeatable) overrides a drive config key for both controllers,
e.g. the compensated command's limit.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

from ssmr_cli.config.drive import DriveConfig
from ssmr_cli.config.loader import load_config
from ssmr_cli.drive.loop import drive

TRAJECTORIES = Path(__file__).resolve().parent.parent / "trajectories"
SEEDS = (0, 1, 2)
MANOEUVRES = ("straight", "circular", "bow")


def run(manoeuvre: str, controller: str, estimator: str, seed: int, out: Path,
        extra: dict[str, object]) -> pd.DataFrame:
    over: dict[str, object] = {"output_dir": str(out), "seed": seed,
                               "controller.kind": controller, "robot.pose_source": "truth",
                               "controller.estimator.fallback": False, **extra}
    if controller != "smc":
        over["controller.estimator.kind"] = estimator
    res = drive(load_config(TRAJECTORIES / f"{manoeuvre}.yaml", DriveConfig, over))
    return pd.read_csv(res.path / "log.csv")


def dis(log: pd.DataFrame) -> np.ndarray:
    """The distance error of every row (m), from the true pose."""
    col = {c: log[c].to_numpy(dtype=float) for c in ("x_d_m", "x_true_m", "y_d_m", "y_true_m")}
    return np.hypot(col["x_d_m"] - col["x_true_m"], col["y_d_m"] - col["y_true_m"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--estimator", action="append", choices=("oracle", "learned"))
    args = ap.parse_args()
    extra = {k: yaml.safe_load(v) for k, v in (s.split("=", 1) for s in args.set)}
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        for est in args.estimator or ["oracle", "learned"]:
            print(f"estimator {est}{' ' + str(extra) if extra else ''}")
            for seed in SEEDS:
                cells = []
                for c in ("smc", "smc-ss"):
                    log = run("circular", c, est, seed, out, extra)
                    d, t = dis(log), log.t_s.to_numpy()
                    j = int(np.argmax(d < 0.05))
                    k = int(np.argmax(np.where((t > t[j]) & (t < t[j] + 4), d, 0.0)))
                    cells.append(f"{c}: within 5 cm at {t[j]:.1f} s, {log.vx_true_mps[j]:.2f} m/s,"
                                 f" next peak {100 * d[k]:.1f} cm; mean dis {100 * d.mean():.2f}"
                                 f" cm, from 5 s {100 * d[t >= 5].mean():.2f} cm")
                print(f"  circle seed {seed}: " + " | ".join(cells))
            for m in MANOEUVRES:
                means = {c: np.mean([dis(run(m, c, est, s, out, extra)).mean() for s in SEEDS])
                         for c in ("smc", "smc-ss")}
                print(f"  {m}: mean dis impr. {100 * (1 - means['smc-ss'] / means['smc']):+.1f} %")


if __name__ == "__main__":
    main()
