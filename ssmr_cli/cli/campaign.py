"""``ssmr campaign CONFIG.yaml``: many drives on the simulator from one grid."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer
from rich.markup import escape

from ssmr_cli.cli.common import announce_compile, cli_errors
from ssmr_cli.config.paths import cli_path
from ssmr_cli.errors import RunInterrupted

if TYPE_CHECKING:
    from ssmr_cli.drive.campaign import CampaignItem, CampaignResult
    from ssmr_cli.drive.loop import RunResult

HELP = """Drive a grid of manoeuvres x controllers x terrains x seeds on the simulator.

Each drive is an ordinary run folder (log.csv + run.yaml) under output_dir, indexed in
campaign.csv. Manoeuvres are the shipped ones unless drive_configs gives files. Example
config (paths relative to the config file; --output relative to the working directory):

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
    # escape: typer renders help as rich markup, where "[straight, circular, bow]" would read
    # as a tag and vanish from the example
    @app.command("campaign", help=escape(HELP))
    def campaign(
        config: Annotated[Path, typer.Argument(help="Campaign config (YAML)")],
        output: Annotated[
            Path | None, typer.Option("--output", "-o", help="Override output_dir")
        ] = None,
    ) -> None:
        try:
            with cli_errors():
                result = _run(config, output)
        except KeyboardInterrupt:  # outside a drive, which ends itself as interrupted
            result = None
        if result is None or result.interrupted:
            # the interrupted drive says why (Ctrl-C: 130; drive() ends a drive the same way on
            # SIGTERM/SIGHUP, with their codes); none did if Ctrl-C came between drives
            last = result.runs[-1][1] if result is not None and result.runs else None
            if last is not None and last.ended == "interrupted":
                print(f"error: {last.message}", file=sys.stderr)
                raise typer.Exit(code=last.exit_code)
            print("error: interrupted by the user (Ctrl-C)", file=sys.stderr)
            raise typer.Exit(code=RunInterrupted.exit_code)
        # this invocation's drives only: campaign.csv may also hold an earlier campaign's rows
        if result.failed:
            raise typer.Exit(code=1)


def _run(config: Path, output: Path | None) -> CampaignResult:
    from ssmr_cli.config.campaign import CampaignConfig
    from ssmr_cli.config.loader import load_config
    from ssmr_cli.drive.campaign import run_campaign

    cfg = load_config(config, CampaignConfig)
    announce_compile(cfg.uses_checkpoint())  # the first SMC-SS drive compiles the engine
    base = config.absolute().parent
    if output is not None:
        cfg.output_dir = str(cli_path(output))

    def report(item: CampaignItem, res: RunResult) -> None:
        typer.echo(f"{res.path.name}: {res.ended}")

    result = run_campaign(cfg, base, report, source=str(config))
    typer.echo(f"index: {result.index}")
    return result
