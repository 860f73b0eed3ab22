"""``ssmr import CONFIG.yaml``: a ROS 1 or ROS 2 bag into a run folder."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ssmr_cli.cli.common import cli_errors

HELP = """Import a ROS bag (ROS 1 .bag, ROS 2 sqlite3 or MCAP) into a run folder.

The config names the bag, the run folder to write and which topic plays which role \
(defaults: a RosAria Pioneer, /RosAria/cmd_vel, /RosAria/pose, /imu/data, /rtk/odom); \
paths in it are relative to the config file. The run folder (log.csv at the robot's \
control cycles, labels by Eqs. 10-15, run.yaml) is what train, evaluate and plot read.

Your recording: copy the template examples/rosbag/import-rosaria.yaml (every key, \
commented) and set bag: to it. Example, reading back the bag that \
"ssmr export examples/rosbag/circular-run" writes:

  ssmr import examples/rosbag/import-circular-run.yaml
"""


def register(app: typer.Typer) -> None:
    @app.command("import", help=HELP)
    def import_command(
        config: Annotated[Path, typer.Argument(help="Import config (YAML).")],
    ) -> None:
        with cli_errors():
            import pandas as pd

            from ssmr_cli.interchange.bag_import import import_from_yaml
            from ssmr_cli.runs.schema import LOG_FILE

            folder = import_from_yaml(config)
            log = pd.read_csv(folder / LOG_FILE, usecols=["t_s"])
            typer.echo(f"imported {len(log)} cycles ({log['t_s'].iloc[-1] - log['t_s'].iloc[0]:.1f}"
                       f" s) into {folder}")
