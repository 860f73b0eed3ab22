"""``ssmr train`` configuration: the run folders (and raw logs to import first), where results
go, and the training settings. Paths are relative to the config file (``ConfigPath``)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

from pydantic import Field, model_validator

from ssmr_cli.config.loader import StrictModel
from ssmr_cli.config.paths import ConfigPath
from ssmr_cli.config.profile import ProfileRef
from ssmr_cli.model.architectures import InputSet, SkidArch, SlipArch, min_window
from ssmr_cli.model.geometry import RobotProfile, load_profile
from ssmr_cli.model.kinematics import SLIP_F1_THRESHOLD


class ImportConfig(StrictModel):
    """A raw CSV to import into a run folder before training (``ssmr train`` runs the import,
    :mod:`ssmr_cli.interchange.warthog`; training itself reads only run folders)."""

    csv: ConfigPath
    out: ConfigPath
    format: Literal["drive"] = "drive"
    #: recorded in the run's run.yaml (e.g. grass, asphalt)
    terrain: str = "unknown"
    #: span of the least-squares velocity behind the slip and skid labels, s
    label_window_s: float = Field(1.0, gt=0.0)


class SplitConfig(StrictModel):
    """Divide the runs listed in ``data.train`` by run: a seeded shuffle, then these shares go
    to validation and test (at least one run each when the share is > 0)."""

    val: float = Field(0.15, ge=0.0, lt=1.0)
    test: float = Field(0.15, ge=0.0, lt=1.0)
    seed: int = 0

    @model_validator(mode="after")
    def _leaves_training(self) -> SplitConfig:
        if self.val + self.test >= 1.0:
            raise ValueError("val + test must leave runs for training (sum < 1)")
        return self


class DataConfig(StrictModel):
    """Run folders (paths or globs, relative to the config file). Validation: ``val``
    runs if given; else ``split``; else the last ``val_tail_fraction`` of each training run
    (cut in time, no window crosses the cut)."""

    train: list[ConfigPath] = Field(min_length=1)
    val: list[ConfigPath] = Field(default_factory=list)
    test: list[ConfigPath] = Field(default_factory=list)
    split: SplitConfig | None = None
    val_tail_fraction: float = Field(0.2, gt=0.0, lt=1.0)
    imports: list[ImportConfig] = Field(default_factory=list)
    #: joint training: runs (paths or globs, e.g. simulated drives of a calibrated twin)
    #: whose windows join the networks' training windows, of a plain training and of every
    #: fold of a cross-validation, but that are never a fold, never validate and are never
    #: tested; the scalers, the baselines and the OOD fit stay on the other training runs'
    #: windows (those of the robot the model estimates for)
    extra_train: list[ConfigPath] = Field(default_factory=list)
    #: with extra_train (required there): the share of the networks' training windows drawn
    #: from the extra runs, e.g. 0.5 (as many as the real ones); max_train_windows caps the
    #: sum, the real windows getting (1 - extra_share) of it
    extra_share: float | None = Field(None, gt=0.0, lt=1.0)

    @model_validator(mode="after")
    def _extra_needs_share(self) -> DataConfig:
        if self.extra_train and self.extra_share is None:
            raise ValueError("extra_share: required with extra_train (the share of the "
                             "training windows drawn from the extra runs, e.g. 0.5)")
        if self.extra_share is not None and not self.extra_train:
            raise ValueError("extra_share: only with extra_train (no extra runs given)")
        return self


class OutputConfig(StrictModel):
    """Where results go. ``checkpoint`` is required except in cross-validation, which trains
    one model per fold and keeps none. ``summary_csv`` (mean and spread of every metric over
    the folds, or over the test runs when there are several): default beside ``metrics_csv``,
    ``<name>-summary.csv``. With several training ``seeds``: ``seeds_csv`` (every seed's
    metrics, column ``seed``; default ``<name>-seeds.csv``) and ``seeds_summary_csv`` (mean
    and sample standard deviation of every metric over the seeds; default
    ``<name>-seeds-summary.csv``)."""

    checkpoint: ConfigPath | None = None
    metrics_csv: ConfigPath
    summary_csv: ConfigPath | None = None
    seeds_csv: ConfigPath | None = None
    seeds_summary_csv: ConfigPath | None = None
    #: replace existing output files (otherwise one is an error before training)
    overwrite: bool = False
    #: write inside the ssmr package's own folder (its shipped checkpoints included):
    #: refused unless set (--allow-package-write)
    allow_package_write: bool = False

    def _beside_metrics(self, given: str | None, suffix: str) -> Path:
        if given is not None:
            return Path(given)
        m = Path(self.metrics_csv)
        return m.with_name(f"{m.stem}-{suffix}{m.suffix or '.csv'}")

    @property
    def summary_path(self) -> Path:
        return self._beside_metrics(self.summary_csv, "summary")

    @property
    def seeds_path(self) -> Path:
        return self._beside_metrics(self.seeds_csv, "seeds")

    @property
    def seeds_summary_path(self) -> Path:
        return self._beside_metrics(self.seeds_summary_csv, "seeds-summary")


#: The predictors the metrics compare with the networks (``baselines``): ``constants`` are the
#: training mean, training median and the test windows' own mean; the rest are
#: :mod:`ssmr_cli.estimation.baselines` on window summaries.
BaselineName = Literal["constants", "ridge", "ridge-l1", "gbm-l1"]


class TrainConfig(StrictModel):
    """``ssmr train`` configuration. Defaults: Table 1 batch sizes; 50-sample windows at 10 Hz
    (one sample per 100 ms control cycle, 5 s of history) and an estimate every 0.2 s (5 Hz,
    as in Fig. 16)."""

    #: a shipped profile's name or a profile file's path (relative to this file)
    robot: ProfileRef = "pioneer-3at"
    data: DataConfig
    out: OutputConfig
    window: int = Field(50, ge=2)
    rate_hz: float = Field(10.0, gt=0.0, le=1000.0)
    period_s: float = Field(0.2, gt=0.0, le=60.0)
    min_wheel_speed_mps: float = Field(0.05, ge=0.0)
    slip_min_speed_mps: float = Field(0.05, ge=0.0)
    max_abs_slip: float = Field(1.0, gt=0.0)
    slip_f1_threshold: float = Field(SLIP_F1_THRESHOLD, gt=0.0, lt=1.0)
    epochs: int = Field(30, ge=1)
    patience: int = Field(5, ge=1)
    learning_rate: float = Field(1e-3, gt=0.0)
    #: mse; huber (quadratic within 1 std of the label, linear beyond: heavy-tailed labels);
    #: l1 (the absolute error: the MAE the tables report, minimised by the median)
    loss: Literal["mse", "huber", "l1"] = "mse"
    #: leave-one-run-out: one fold per run of data.train, tested on that run and trained on the
    #: others (the last val_tail_fraction of each validates); metrics per fold and a summary
    cross_validation: Literal["none", "leave-one-run-out"] = "none"
    #: predictors evaluated on the same validation and test windows as the networks
    baselines: list[BaselineName] = Field(default_factory=list)
    slip_batch_size: int = Field(SlipArch().batch_size, ge=1)
    skid_batch_size: int = Field(SkidArch().batch_size, ge=1)
    max_train_windows: int | None = Field(None, ge=1)
    #: pad each run's start with rest rows (the robot stood still before t = 0), so the
    #: models see, and the online estimator can answer, the first windows of a run
    pad_start: bool = False
    #: the training seed: the networks' initial weights, the batch order, the sample of
    #: training windows (max_train_windows) and the boosted trees (data.split.seed, which
    #: runs test, is separate)
    seed: int = 0
    #: several training seeds (e.g. [0, 1, 2]): one model pair per seed on the same data; the
    #: checkpoint, metrics_csv and summary_csv are the first seed's (exactly what ``seed:``
    #: with that seed gives), out.seeds_csv and out.seeds_summary_csv every seed's metrics and
    #: their mean and spread. Empty: one training, with ``seed``.
    seeds: list[Annotated[int, Field(ge=0)]] = Field(default_factory=list)
    threads: int = Field(1, ge=1, le=256)
    #: fine-tuning: a checkpoint (``ssmr train``'s output, e.g. a model pretrained on
    #: simulated drives) whose slip and skid weights both networks start from instead of
    #: random ones; its robot geometry, rate and window must be this config's. The input
    #: and label scalers are fitted on this config's training windows as always (each
    #: domain standardised on its own data), so only the weights carry over. In
    #: cross-validation every fold starts from it. A list (one checkpoint per member, as
    #: many as ``members``): member k starts from entry k, e.g. networks pretrained with
    #: other seeds or on other simulated grounds, so the members differ in more than their
    #: batch order; each entry is checked as a single one is.
    init_checkpoint: ConfigPath | list[ConfigPath] | None = None
    #: a deep ensemble (Lakshminarayanan et al. 2017): K networks per model, trained one
    #: after another on the same windows, scalers and settings with the training seeds
    #: seed, seed + 1, ... (the initial weights, unless init_checkpoint gives them, and the
    #: batch order); the estimate is their mean. One checkpoint holds the K members; in
    #: cross-validation each fold trains K and scores their mean. 1: one network per model.
    members: int = Field(1, ge=1, le=16)
    #: the estimators' inputs: ``paper`` (Section V: commands and IMU; the default) or,
    #: beyond the paper, ``paper+wheels`` (also the no-slip velocity of the measured wheel
    #: speeds, v_Ix and omega_I of Eqs. 11 and 15); recorded in the checkpoint (its feature
    #: lists), computed online from each Observation's wheel speeds
    inputs: InputSet = "paper"

    @model_validator(mode="after")
    def _check(self) -> TrainConfig:
        need = max(min_window(SlipArch()), min_window(SkidArch()))
        if self.window < need:
            raise ValueError(f"window: must be at least {need} samples (the convolutions' span)")
        k = self.period_s * self.rate_hz
        if abs(k - round(k)) > 1e-6 or round(k) < 1:
            raise ValueError("period_s: period_s * rate_hz must be a whole number of samples >= 1")
        if self.cross_validation == "none" and self.out.checkpoint is None:
            raise ValueError("out.checkpoint: required (only cross-validation keeps no model)")
        if self.seeds:
            if len(set(self.seeds)) != len(self.seeds):
                raise ValueError(f"seeds: each seed once, got {self.seeds}")
            if "seed" in self.model_fields_set and self.seed != self.seeds[0]:
                raise ValueError(f"seed: {self.seed} is not seeds[0] ({self.seeds[0]}), the "
                                 "seed of the checkpoint; give seeds alone")
            if self.cross_validation != "none":
                raise ValueError("seeds: not with cross_validation (train each seed's folds "
                                 "with its own config)")
        if isinstance(self.init_checkpoint, list) and len(self.init_checkpoint) != self.members:
            raise ValueError(f"init_checkpoint: a list of {len(self.init_checkpoint)} "
                             f"checkpoint{'s' if len(self.init_checkpoint) != 1 else ''}, "
                             f"but members is {self.members}: give one per member (member k "
                             "starts from entry k), or one path for every member")
        if self.cross_validation != "none" and (self.data.val or self.data.test
                                                or self.data.split):
            raise ValueError("cross_validation: the folds come from data.train alone; "
                             "remove data.val, data.test and data.split")
        return self

    def member_start(self, member: int) -> tuple[str, str] | None:
        """Where member ``member`` starts from: ``(field, path)``, the field as an error names
        it (``init_checkpoint``, or ``init_checkpoint[k]`` for entry k of a list); None for
        random weights."""
        if self.init_checkpoint is None:
            return None
        if isinstance(self.init_checkpoint, list):
            return f"init_checkpoint[{member}]", self.init_checkpoint[member]
        return "init_checkpoint", self.init_checkpoint

    @property
    def training_seeds(self) -> list[int]:
        """The seeds to train with, the checkpoint's first."""
        return list(self.seeds) or [self.seed]

    @property
    def period_samples(self) -> int:
        return round(self.period_s * self.rate_hz)

    @property
    def profile(self) -> RobotProfile:
        return load_profile(self.robot)
