"""``ssmr campaign CONFIG.yaml``: many drives on the simulator from one grid."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from ssmr_cli.cli.common import cli_errors

if TYPE_CHECKING:
    from ssmr_cli.drive.campaign import CampaignItem
    from ssmr_cli.drive.loop import RunResult

HELP = """Drive a grid of manoeuvres x controllers x terrains x seeds on the simulator.

Each drive is an ordinary run folder (log.csv + run.yaml) under output_dir, indexed in
campaign.csv. Example config (paths relative to the config file):

  manoeuvres: [straight, circular, bow]
  controllers: [smc, smc-ss]
  estimator: oracle          # for smc-ss: oracle | learned
  terrains: [grass]
  seeds: [0, 1, 2]           # trial = position in this list, from 1
  output_dir: ../../runs/paper-sim

Examples:

  ssmr campaign configs/campaign/paper-grass.yaml

  ssmr campaign configs/campaign/training-grass.yaml
"""


def register(app: typer.Typer) -> None:
    @app.command("campaign", help=HELP)
    def campaign(
        config: Annotated[Path, typer.Argument(help="Campaign config (YAML)")],
        output: Annotated[
            Path | None, typer.Option("--output", "-o", help="Override output_dir")
        ] = None,
    ) -> None:
        with cli_errors():
            from ssmr_cli.config.campaign import CampaignConfig
            from ssmr_cli.config.loader import load_config
            from ssmr_cli.drive.campaign import run_campaign

            cfg = load_config(config, CampaignConfig)
            base = config.resolve().parent
            out = output if output is not None else base / cfg.output_dir
            cfg.output_dir = str(out)

            def report(item: CampaignItem, res: RunResult) -> None:
                typer.echo(f"{res.path.name}: {res.ended}")

            index = run_campaign(cfg, base, report)
            typer.echo(f"index: {index}")
            failed = [
                ln for ln in index.read_text().splitlines()[1:] if not ln.endswith("completed")
            ]
            if failed:
                raise typer.Exit(code=1)
