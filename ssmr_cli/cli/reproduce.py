"""``ssmr reproduce CONFIG.yaml``: the paper's results section in one folder -- the campaign,
evaluate, stats and plot as their own commands do them, and report.md / report.html setting
our tables beside the paper's printed values."""

from __future__ import annotations

import datetime as dt
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer
from rich.markup import escape

from ssmr_cli.cli.common import announce_compile, cli_errors
from ssmr_cli.cli.evaluate import ResultFolder, run_evaluate
from ssmr_cli.cli.plot import run_plot
from ssmr_cli.cli.stats import run_stats
from ssmr_cli.config.evaluate import EvaluateConfig
from ssmr_cli.config.loader import load_config, validate
from ssmr_cli.config.plot import EstimatorFigureSet, FigureSet, PlotConfig, TablesConfig
from ssmr_cli.config.reproduce import ReproduceConfig
from ssmr_cli.config.stats import StatsConfig
from ssmr_cli.errors import DataError, RunInterrupted

if TYPE_CHECKING:
    from ssmr_cli.campaign.grid import ItemKey
    from ssmr_cli.campaign.runner import CampaignResult

HELP = """Reproduce the paper's results section from one config: the campaign, then evaluate,
stats and plot on its runs, all in one folder (campaign/, evaluate/, stats/, plot/), with
report.md and report.html (figures inline) that set each of our tables beside the paper's
printed values and say where they differ.

Example config (paths relative to it; the default output is runs/reproduce-<config name>):

  output: ../../runs/reproduce-paper-grass
  campaign: ../campaign/paper-grass.yaml      # its grid; output_dir -> output/campaign
  printed: ../../examples/paper-tables/printed.csv   # the paper's printed cells
  evaluate: {baseline: smc}                   # ssmr evaluate keys, but runs/printed/output
  stats: {metrics: [mean_dis_cm, rms_dis_cm], blocks: manoeuvre, controllers: [smc, smc-ss]}
  figures_trial: 1                            # the trial drawn in the figures
  paper_table8: {far_p: 0.034, finner_p: 0.004}
  paper_tables9_10: {slip_mae_pct: 7.06, slip_smape_pct: 15.74, slip_f1_pct: 87.01,
                     skid_mae_mmps: 12.35, skid_smape_pct: 26.43, skid_acc_pct: 97.73}

Example:

  ssmr reproduce configs/reproduce/paper-grass.yaml
"""


def _campaign(cfg: ReproduceConfig, folder: Path) -> CampaignResult:
    from ssmr_cli.campaign.executors import PoolExecutor, default_workers
    from ssmr_cli.campaign.runner import run_campaign
    from ssmr_cli.config.campaign import CampaignConfig

    source = Path(cfg.campaign)
    campaign = load_config(source, CampaignConfig)
    campaign.output_dir = str(folder / "campaign")
    announce_compile(campaign.uses_checkpoint())
    workers = default_workers()
    result = run_campaign(campaign, source.parent, PoolExecutor(workers) if workers > 1 else None,
                          lambda job, res: typer.echo(f"{res.run or job.config.name}: {res.ended}"),
                          source=str(source))
    if result.interrupted:
        raise RunInterrupted("interrupted by the user (Ctrl-C) during the campaign; the runs "
                             f"so far are in {folder / 'campaign'}")
    if result.failed:
        names = ", ".join(res.run or str(job.config.name) for job, res in result.failed)
        raise DataError(f"{len(result.failed)} drive(s) of the campaign failed: {names}")
    return result


def reproduce(cfg: ReproduceConfig, config: Path, output: Path | None) -> Path:
    """Campaign, evaluate, stats, plot and the report into one fresh folder; returns it."""
    from ssmr_cli.analysis.output import result_folder

    # the stages' configs are checked before the first drive (runs: a placeholder)
    where = f"{config}: "
    validate(EvaluateConfig, {**cfg.evaluate, "runs": ["-"]}, where + "evaluate")
    validate(StatsConfig, {**cfg.stats, "metrics_csv": ["-"]}, where + "stats")
    folder, note = result_folder(output or cfg.output, "reproduce", config)
    if note:
        print(f"note: {note}")
    result = _campaign(cfg, folder)
    runs = [path for _, path in _run_paths(result)]

    printed = ({"printed": {"csv": cfg.printed, "average_decimals": cfg.average_decimals}}
               if cfg.printed else {})
    ecfg = validate(EvaluateConfig, {**cfg.evaluate, "runs": [str(p) for p in runs],
                                     **printed}, where + "evaluate")
    evaluation = run_evaluate(ecfg, config, folder / "evaluate")
    scfg = validate(StatsConfig, {**cfg.stats,
                                  "metrics_csv": [str(evaluation / "per_run.csv")]},
                    where + "stats")
    stats = run_stats(scfg, config, folder / "stats")
    figures = _plot_config(cfg, result, evaluation)
    written = run_plot(figures, config, folder / "plot")
    _write_report(cfg, config, folder, evaluation, stats, written, scfg.alpha)
    return folder


def _plot_config(cfg: ReproduceConfig, result: CampaignResult, evaluation: Path) -> PlotConfig:
    """One figure set per manoeuvre (its ``figures_trial`` runs, every controller), the
    estimator figures of that trial's learned SMC-SS runs, and the tables."""
    chosen = [(it, path) for it, path in _run_paths(result) if it.trial == cfg.figures_trial]
    if not chosen:
        raise DataError(f"figures_trial: the campaign has no trial {cfg.figures_trial}")
    manoeuvres = list(dict.fromkeys(it.manoeuvre for it, _ in chosen))
    figures = [FigureSet(name=f"{m}-trial{cfg.figures_trial}",
                         runs=[str(path) for it, path in chosen if it.manoeuvre == m])
               for m in manoeuvres]
    learned = [str(path) for it, path in chosen
               if it.controller == "smc-ss" and _estimator(path) == "learned"]
    estimator = [EstimatorFigureSet(runs=learned)] if learned else []
    return PlotConfig(formats=cfg.formats, figures=figures, estimator_figures=estimator,
                      tables=TablesConfig(evaluation=str(evaluation),
                                          estimator_labels={"learned": "CNN-LSTM"}))


def _run_paths(result: CampaignResult) -> list[tuple[ItemKey, Path]]:
    """The campaign's drives that made a run folder: their keys and folders."""
    return [(job.key, Path(job.config.output_dir) / res.run)
            for job, res in result.runs if res.run is not None]


def _estimator(run: Path) -> Any:
    from ssmr_cli.runs.reader import read_meta

    return (read_meta(run).get("estimator") or {}).get("kind")


def _write_report(cfg: ReproduceConfig, config: Path, folder: Path, evaluation: Path,
                  stats: Path, written: list[Path], alpha: float) -> None:
    import pandas as pd

    from ssmr_cli import __version__
    from ssmr_cli.analysis.reproduction import (
        Report,
        direction_summary,
        estimator_rows,
        figure_caption,
        machine_line,
        pngs,
        side_by_side,
        stats_rows,
        to_html,
        to_markdown,
    )

    report = Report(f"Reproduction: {config.name}")
    per_run = pd.read_csv(evaluation / "per_run.csv")
    terrains = ", ".join(sorted(per_run["terrain"].astype(str).unique()))
    machine = machine_line().removeprefix("machine: ")
    report.p(f"ssmr {__version__}, {dt.datetime.now(dt.UTC):%Y-%m-%d %H:%M} UTC, on "
             f"{machine}. {len(per_run)} runs on {terrains}; campaign {cfg.campaign}. "
             "The paper's values come from a real Pioneer 3-AT; ours "
             "from the simulator, so equal numbers are not expected: the verdicts say where "
             "the two differ by more than the paper's rounding.")
    report.p("Folders: campaign/ (the runs), evaluate/ (per_run.csv, averages.csv, "
             "improvements.csv, printed_comparison.csv), stats/ (far.csv, finner.csv, "
             "table8.csv), plot/ (figures, tables/ in Markdown and LaTeX).")
    report.h(2, "Tables 6-7: tracking averages and SMC-SS improvements")
    comparison = evaluation / "printed_comparison.csv"
    if comparison.is_file():
        rows = side_by_side(pd.read_csv(comparison))
        differ = int((rows["verdict"] == "differs").sum())
        report.p(f"{differ} of {len(rows)} printed cells differ from ours by more than "
                 f"rounding. {direction_summary(rows)}")
        report.table(rows)
    else:
        report.p("No printed values given (printed:): our averages only.")
        report.table(pd.read_csv(evaluation / "averages.csv").round(2))
    report.h(2, "Table 8: Friedman aligned ranks and Finner")
    framing = (stats / "framing.txt").read_text(encoding="utf-8").strip()
    t8 = cfg.paper_table8
    report.table(stats_rows(pd.read_csv(stats / "far.csv"), pd.read_csv(stats / "finner.csv"),
                            t8.far_p if t8 else None, t8.finner_p if t8 else None, alpha))
    report.pre(framing)
    estimators = evaluation / "estimators.csv"
    if estimators.is_file():
        report.h(2, "Tables 9-10: the learned estimators")
        t910 = cfg.paper_tables9_10
        per_manoeuvre = pd.read_csv(estimators)
        report.p("Over all runs, beside the paper's printed values (its real Pioneer on grass; "
                 "ours on the simulator):")
        report.table(estimator_rows(per_manoeuvre, t910.model_dump() if t910 else None))
        report.p("Per manoeuvre:")
        report.table(per_manoeuvre.round(3))
    report.h(2, "Figures (Figs. 4-17)")
    for png in pngs(written):
        report.img(png, figure_caption(png))
    (folder / "report.md").write_text(to_markdown(report, folder), encoding="utf-8")
    (folder / "report.html").write_text(to_html(report), encoding="utf-8")


def register(app: typer.Typer) -> None:
    @app.command("reproduce", help=escape(HELP))
    def reproduce_command(
        config: Annotated[Path, typer.Argument(help="Reproduce config (YAML)")],
        output: ResultFolder = None,
    ) -> None:
        with cli_errors():
            cfg = load_config(config, ReproduceConfig)
            folder = reproduce(cfg, config, output)
            print(f"report: {folder / 'report.md'} and {folder / 'report.html'}")
            sys.stdout.flush()
