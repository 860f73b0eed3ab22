"""In-process simulator backend: ``sim://TERRAIN?seed=N[&model=vehicle][&cycle_ms=100]``."""

from __future__ import annotations

import time
from typing import Any
from urllib.parse import parse_qs, urlsplit

from ssmr_cli.errors import ConfigError
from ssmr_cli.model.geometry import RobotProfile
from ssmr_cli.robot.base import Observation
from ssmr_cli.sim.sensors import average_imu
from ssmr_cli.sim.terrain import PRESETS
from ssmr_cli.sim.vehicle import VehicleLevelSim


def parse_sim_url(url: str, default_seed: int = 0) -> dict[str, Any]:
    """``sim://grass?seed=3`` -> {terrain, seed, model, cycle_s}; errors name the URL."""
    parts = urlsplit(url)
    if parts.scheme != "sim":
        raise ConfigError(f"robot URL {url!r}: not a sim:// URL")
    terrain = parts.netloc or parts.path.strip("/") or "grass"
    if terrain not in PRESETS:
        raise ConfigError(
            f"robot URL {url!r}: unknown terrain {terrain!r}; expected one of {sorted(PRESETS)}"
        )
    q = {k: v[-1] for k, v in parse_qs(parts.query, keep_blank_values=True).items()}
    known = {"seed", "model", "cycle_ms"}
    unknown = sorted(set(q) - known)
    if unknown:
        raise ConfigError(
            f"robot URL {url!r}: unknown parameter(s) {unknown}; known: {sorted(known)}"
        )
    try:
        seed = int(q.get("seed", default_seed))
        cycle_ms = float(q.get("cycle_ms", 100))
    except ValueError:
        raise ConfigError(
            f"robot URL {url!r}: seed must be an integer and cycle_ms a number"
        ) from None
    if seed < 0 or not (10 <= cycle_ms <= 1000) or cycle_ms % 10:
        raise ConfigError(
            f"robot URL {url!r}: seed must be >= 0 and cycle_ms a multiple of 10 in [10, 1000]"
        )
    from ssmr_cli.sim import DEFAULT_MODEL, MODELS

    model = q.get("model", DEFAULT_MODEL)

    if model not in MODELS:
        raise ConfigError(
            f"robot URL {url!r}: unknown model {model!r}; expected one of {sorted(MODELS)}"
        )
    return {"terrain": terrain, "seed": seed, "model": model, "cycle_s": cycle_ms / 1000.0}


class SimRobot:
    """The simulated Pioneer 3-AT behind the Robot interface, stepped one cycle at a time."""

    def __init__(
        self, url: str, profile: RobotProfile, default_seed: int = 0, realtime: bool = False
    ) -> None:
        from ssmr_cli.sim import MODELS

        spec = parse_sim_url(url, default_seed)
        self.url = url
        self.profile = profile
        self.cycle_s: float = spec["cycle_s"]
        self.spec = spec
        self.sim: VehicleLevelSim = MODELS[spec["model"]](
            PRESETS[spec["terrain"]], spec["seed"], profile=profile
        )
        self.realtime = realtime
        self._t_wall0 = 0.0
        self._open = False
        self._commands = 0

    def _observe(self) -> Observation:
        s = self.sim
        wl, wr = s.wheel_speeds()
        ox, oy, oth = s.odometry()
        gps = s.drain_gps()
        return Observation(
            t_s=s.t_s,
            wheel_l_radps=wl,
            wheel_r_radps=wr,
            odom_x_m=ox,
            odom_y_m=oy,
            odom_theta_rad=oth,
            imu=average_imu(s.drain_imu()),
            gps=gps[-1] if gps else None,
            gps_new=bool(gps),
            truth=s.truth(),
        )

    def open(self) -> Observation:
        self._open = True
        self._t_wall0 = time.monotonic()
        return self._observe()

    def step(self) -> Observation:
        self.sim.advance(self.cycle_s)
        if self.realtime:
            delay = self._t_wall0 + self.sim.t_s - time.monotonic()
            if delay > 0:
                time.sleep(delay)
        return self._observe()

    def command(self, v_mps: float, w_radps: float) -> None:
        self._commands += 1
        self.sim.command(v_mps, w_radps)

    def stop(self) -> None:
        self.sim.command(0.0, 0.0)

    def close(self) -> None:
        if self._open:
            self.stop()
            self._open = False

    def actual_slip(self) -> tuple[float, float]:
        return self.sim.actual_slip()

    def stats(self) -> dict[str, Any]:
        return {"backend": "sim", "commands": self._commands, **self.sim.describe()}
