"""``ssmr export RUN_FOLDER``: a run folder as a ROS 2 bag in MCAP storage."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ssmr_cli.cli.common import cli_errors

HELP = """Export a run folder as a ROS 2 bag (MCAP storage) for Foxglove, PlotJuggler or rviz.

Topics: /RosAria/cmd_vel (Twist), /RosAria/pose (wheel odometry), /joint_states (wheel \
speeds), /imu/data (Imu), /rtk/odom (the pose), /ssmr/desired (desired pose), /ssmr/<column> \
(Float64: errors, estimates, labels) and /ssmr/run (run.yaml). ssmr import reads it back \
to the same log. The bag is never overwritten.

Example, a shipped run of the simulator (writes examples/rosbag/circular-run-mcap):

  ssmr export examples/rosbag/circular-run
"""


def register(app: typer.Typer) -> None:
    @app.command("export", help=HELP)
    def export_command(
        run_folder: Annotated[Path, typer.Argument(help="Run folder (log.csv + run.yaml).")],
        output: Annotated[Path | None, typer.Option(
            "--output", "-o", help="Bag folder to write (default RUN_FOLDER-mcap).")] = None,
    ) -> None:
        with cli_errors():
            from ssmr_cli.interchange.mcap_export import export_run

            out = output if output is not None else run_folder.with_name(
                run_folder.name + "-mcap")
            bag = export_run(run_folder, out)
            typer.echo(f"exported {run_folder} to {bag}")
