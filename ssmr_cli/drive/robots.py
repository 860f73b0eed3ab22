"""Open a Robot backend from its URL: ``sim://...`` in process, anything else over links."""

from __future__ import annotations

from urllib.parse import urlsplit

from ssmr_cli.config.drive import RobotConfig
from ssmr_cli.errors import ConfigError
from ssmr_cli.model.geometry import PROFILES
from ssmr_cli.robot.base import Robot


def open_robot(cfg: RobotConfig, seed: int = 0, realtime: bool = False) -> Robot:
    profile = PROFILES[cfg.profile]
    scheme = urlsplit(cfg.url).scheme
    if scheme == "sim":
        from ssmr_cli.robot.sim_backend import SimRobot

        return SimRobot(cfg.url, profile, default_seed=seed, realtime=realtime)
    try:
        from ssmr_cli.robot.links_backend import LinksRobot
    except ModuleNotFoundError:
        raise ConfigError(
            f"robot.url: {cfg.url!r}: the serial/TCP robot backend is not installed in this "
            "version; use sim://TERRAIN"
        ) from None
    return LinksRobot(cfg, profile)
