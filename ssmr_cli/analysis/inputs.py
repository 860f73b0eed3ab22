"""Checks of evaluate/stats/plot inputs that need the data, not only the config: whether the
files a config names exist, whether its baseline has runs, whether runs of several terrains are
mixed. Errors name the config file and the field (``file: field[i]: message``)."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

from ssmr_cli.errors import DataError


def metrics_csv_paths(config: Path, paths: Iterable[str], field: str = "metrics_csv") -> list[Path]:
    """``paths`` (from the config field ``field``, already taken from the config's folder by
    :mod:`ssmr_cli.config.paths`) as files. A missing file is a DataError naming the config
    and the entry (``metrics_csv[1]``): the path alone does not say which config set it."""
    resolved = []
    for i, path in enumerate(paths):
        full = Path(path)
        if not full.is_file():
            raise DataError(f"{config}: {field}[{i}]: {full}: metrics CSV not found")
        resolved.append(full)
    return resolved


def check_baseline(config: Path, field: str, baseline: str | None, explicit: bool,
                   controllers: Iterable[object]) -> str | None:
    """Whether improvements over ``baseline`` can be computed from runs of ``controllers``.

    A baseline the config sets (``explicit``) without runs is a DataError naming the config
    and ``field``, listing the controllers present: without it a typo (``baseline: smcc``)
    silently left out improvements.csv and every "(%)" value. The default baseline (smc)
    without runs only gives the note returned, so runs of other controllers alone can still
    be evaluated; None means nothing to say."""
    from ssmr_cli.analysis.tables import ordered_controllers

    present = ordered_controllers(controllers)
    if baseline is None or baseline in present:
        return None
    listing = ", ".join(present) or "none"
    if explicit:
        raise DataError(f"{config}: {field}: no runs of controller {baseline!r} (present: "
                        f"{listing}); set it to one of them, or to null for no improvements")
    return (f"no runs of the default baseline {baseline!r} (present: {listing}): no "
            f"improvements; set {field}: to compare with another controller")


def mixed_terrains_note(terrains: Iterable[object]) -> str | None:
    """A note when runs of several terrains are averaged together in evaluate's pooled tables
    (it also writes each terrain's: terrain_*.csv, tables/<terrain>/), else None."""
    names = sorted({str(t) for t in terrains if str(t) not in ("", "nan")})
    if len(names) < 2:
        return None
    return (f"runs of {len(names)} terrains ({', '.join(names)}) are averaged together; "
            "each terrain's are in terrain_averages.csv, terrain_improvements.csv, "
            "terrain_estimators.csv and tables/<terrain>/")
