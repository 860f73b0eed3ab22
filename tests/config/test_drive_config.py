"""Bad configs: one clear ``path: dotted.field: message`` error, exit code 2, nothing written."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from ssmr_cli.config.drive import DriveConfig
from ssmr_cli.config.loader import load_config
from ssmr_cli.errors import ConfigError

from ..conftest import TRAJECTORIES

GOOD = (TRAJECTORIES / "straight.yaml").read_text()


@pytest.mark.parametrize("name", ["straight", "circular", "bow"])
def test_shipped_trajectories_load(name: str) -> None:
    cfg = load_config(TRAJECTORIES / f"{name}.yaml", DriveConfig)
    assert cfg.manoeuvre.kind == name
    assert (cfg.initial_error.e_x_m, cfg.initial_error.e_y_m) == (0.3, 0.1)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("manoeuvre: [1, 2", r"not valid YAML"),
        ("- a\n- b\n", r"<root>: expected a mapping"),
        (
            GOOD.replace("duration_s: 45", "duration_s: -3"),
            r"manoeuvre\.duration_s: Input should be greater than 0",
        ),
        (
            GOOD.replace("preset: ssmr", "preset: ssmr\n    lamda1: 2"),
            r"controller\.gains\.lamda1: unknown key",
        ),
        (
            GOOD.replace("preset: ssmr", "preset: ssmr\n    k1: -5.5"),
            r"controller\.gains\.k1: Input should be greater than 0",
        ),
        (
            GOOD.replace("kind: smc ", "kind: pid "),
            r"controller\.kind: Input should be 'smc', 'smc-ss' or 'smc-yd'",
        ),
        (GOOD.replace("trial: 1", "trial: one"), r"trial: Input should be a valid integer"),
        (
            GOOD.replace("fallback: true ", "fallback_band: [2.0, 1.0] "),
            r"controller\.estimator\.fallback_band: .*expected \[FROM, TO\] with 0 < FROM < TO",
        ),
        (
            GOOD.replace("gps_band: [0.10, 0.20]", "gps_band: [0.2, 0.1]"),
            r"controller\.estimator\.gps_band: .*expected \[FROM, TO\] slip residuals",
        ),
        (
            GOOD.replace("fallback: true ", "gps_window_s: 30 "),
            r"controller\.estimator\.gps_window_s: Input should be less than or equal to 12",
        ),
        (
            GOOD.replace("decel_mps2: 0.15", "decel_mps2: 0"),
            r"controller\.limits\.approach\.decel_mps2: Input should be greater than 0",
        ),
        (
            GOOD.replace("decel_mps2: 0.15", "decel_mps2: 0.15\n      brake: 1"),
            r"controller\.limits\.approach\.brake: unknown key",
        ),
        (GOOD.replace("seed: 0", "seed: 0\nspeed: 3"), r"speed: unknown key"),
        (
            GOOD.replace("  duration_s: 45\n", ""),
            r"manoeuvre\.duration_s: required field is missing",
        ),
        (
            GOOD.replace("  profile: pioneer-3at", "  profile: pioneer-3at\n  terrain: sand"),
            r"robot\.terrain: 'sand' contradicts the simulator's terrain 'grass'",
        ),
        (
            GOOD.replace("  profile: pioneer-3at", "  profile: pioneer-3at\n  terrain: wet grass"),
            r"robot\.terrain: String should match pattern",
        ),
    ],
)
def test_bad_config_names_file_and_field(tmp_path: Path, text: str, match: str) -> None:
    p = tmp_path / "bad.yaml"
    p.write_text(text)
    with pytest.raises(ConfigError, match=match) as ei:
        load_config(p, DriveConfig)
    assert str(ei.value).startswith(f"{p}: ")


def test_approach_and_gps_check_can_be_turned_off(tmp_path: Path) -> None:
    """``approach: null`` is the plain command limit; ``gps_band: null`` no GPS slip check (and
    without the fallback there is none either)."""
    p = tmp_path / "off.yaml"
    p.write_text(GOOD.replace("    approach:  ", "    approach: null  #").replace(
        "      v_max_mps: 0.7", "      #").replace("      decel_mps2: 0.15", "      #")
        .replace("gps_band: [0.10, 0.20]", "gps_band: null"))
    cfg = load_config(p, DriveConfig)
    assert cfg.controller.limits.approach is None
    assert cfg.controller.estimator.build_gps_check() is None
    on = load_config(TRAJECTORIES / "straight.yaml", DriveConfig)
    assert on.controller.estimator.build_gps_check() is not None
    off = load_config(TRAJECTORIES / "straight.yaml", DriveConfig,
                      {"controller.estimator.fallback": False})
    assert off.controller.estimator.build_gps_check() is None


def test_missing_file() -> None:
    with pytest.raises(ConfigError, match=r"nope\.yaml: file not found"):
        load_config("nope.yaml", DriveConfig)


@pytest.mark.parametrize(("url", "match"), [
    ("sim://ice?seed=1", r"robot\.url: robot URL 'sim://ice\?seed=1': unknown terrain 'ice'"),
    ("sim://grass?seed=abc", r"robot\.url: .*seed must be an integer"),
    ("simbytes://ice", r"robot\.url: 'simbytes://ice': unknown terrain 'ice'"),
    ("simbytes://grass?seed=-1", r"robot\.url: .*seed >= 0"),
    ("simbytes://grass?model=bogus", r"robot\.url: .*unknown model 'bogus'"),
    ("socket://127.0.0.1", r"robot\.url: 'socket://127\.0\.0\.1': a socket:// URL needs HOST:PORT"),
    ("socket://:8101", r"robot\.url: .*needs HOST:PORT"),
])  # fmt: skip
def test_bad_simulator_urls_are_config_errors(tmp_path: Path, url: str, match: str) -> None:
    """A simulator URL (and a socket:// one's HOST:PORT) is checked with the config, before
    anything is written (exit 2)."""
    with pytest.raises(ConfigError, match=match):
        load_config(TRAJECTORIES / "straight.yaml", DriveConfig,
                    {"robot.url": url, "output_dir": str(tmp_path / "out")})


@pytest.mark.parametrize("name", [".", "..", "..."])
def test_a_run_name_cannot_leave_the_output_folder(name: str) -> None:
    with pytest.raises(ConfigError, match=r"name: .* is not a folder name"):
        load_config(TRAJECTORIES / "straight.yaml", DriveConfig, {"name": name})


def test_a_seed_option_that_the_url_overrides_is_an_error(tmp_path: Path) -> None:
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-m", "ssmr_cli.cli.main", "drive",
                        str(TRAJECTORIES / "straight.yaml"), "--robot", "sim://grass?seed=3",
                        "--seed", "5", "-o", str(tmp_path), "-q"], capture_output=True, text=True)
    assert r.returncode == 2 and "--seed 5 contradicts seed=3 in the robot URL" in r.stderr
    assert not any(tmp_path.iterdir())


def test_cli_bad_config_exit_code_2_and_nothing_written(tmp_path: Path) -> None:
    p = tmp_path / "bad.yaml"
    p.write_text(GOOD.replace("seed: 0", "seed: -1"))
    out = tmp_path / "runs"
    r = subprocess.run(
        [sys.executable, "-m", "ssmr_cli.cli.main", "drive", str(p), "-o", str(out), "-q"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert r.returncode == 2
    assert f"{p}: seed: Input should be greater than or equal to 0" in r.stderr
    assert not out.exists()


@pytest.mark.parametrize(
    ("url", "terrain", "recorded"),
    [("sim://gravel?seed=2", None, "gravel"), ("simbytes://sand", None, "sand"),
     ("sim://", None, "grass"), ("sim://clay", "clay", "clay"),
     ("/dev/ttyUSB0", None, "field"), ("socket://10.0.0.5:8101", "grass", "grass")],
)  # fmt: skip
def test_the_terrain_a_run_records(url: str, terrain: str | None, recorded: str) -> None:
    """A simulator's URL names its terrain; a real robot's is robot.terrain, or "field"."""
    from ssmr_cli.config.drive import RobotConfig

    assert RobotConfig(url=url, terrain=terrain).run_terrain() == recorded
