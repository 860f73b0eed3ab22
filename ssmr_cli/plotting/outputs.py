"""Which files a plot config's figure sets write, checked before anything is drawn."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from ssmr_cli.errors import ConfigError

#: One figure set's outputs, for :func:`check_unique_outputs`: its config field
#: (``figures[1]``), its name, where the name came from if the config did not set it (None if
#: it did), and the file stems it writes.
FigureOutputs = tuple[str, str, str | None, list[str]]


def check_unique_outputs(config: Path, outputs: Sequence[FigureOutputs]) -> None:
    """Each figure set's files must be its own. Two sets with the same default name (two
    trial-1 runs of one manoeuvre: ``straight-trial1``) used to overwrite each other's files,
    and the summary counted them twice. A ConfigError names the later set and the earlier one
    and says to set ``name:``; it is raised before any figure is drawn."""
    owner: dict[str, str] = {}
    for field, name, default_from, stems in outputs:
        for stem in stems:
            if stem in owner:
                where = (f"{field}.name: name {name!r}" if default_from is None
                         else f"{field}: default name {name!r} ({default_from})")
                raise ConfigError(f"{config}: {where} makes {stem}, as {owner[stem]} does; "
                                  "set name: to tell them apart")
            owner[stem] = field
