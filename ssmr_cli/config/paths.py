"""The one path rule of every command.

A path written inside a YAML file is relative to that file's folder; a path given on the
command line is relative to the working directory. ``~`` is expanded in both; an absolute path
stays as it is. Config models declare their path fields (files, folders, globs) as
:data:`ConfigPath` and :func:`ssmr_cli.config.loader.load_config` validates them
with the file's folder as the base, so every command reads paths the same way. A model built
in Python (no file) keeps its paths as given: relative to the working directory.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated, Any

from pydantic import AfterValidator, ValidationInfo

#: The manoeuvre configs shipped with the package (``ssmr_cli/trajectories/<name>.yaml``).
SHIPPED_TRAJECTORIES = Path(__file__).resolve().parent.parent / "trajectories"

#: the key of the validation context that holds the folder of the YAML file being read
BASE_KEY = "config_dir"


def resolve_path(base: Path | str | None, path: str | Path) -> Path:
    """``path`` as read from a file in folder ``base``: ``~`` expanded, a relative path joined
    to ``base`` (the working directory when ``base`` is None), an absolute path unchanged. No
    symlinks are resolved (``..`` is dropped textually) and the path need not exist (globs
    pass through)."""
    p = Path(path).expanduser()
    if not p.is_absolute():
        p = (Path(base).expanduser() if base is not None else Path.cwd()).absolute() / p
    return Path(os.path.normpath(p))  # "configs/campaign/../../runs" reads "runs"


def portable_paths(data: Any, base: Path | str) -> Any:
    """``data`` (nested dicts, lists and strings, e.g. a model's JSON dump) with every string
    that is an absolute path rewritten relative to ``base`` (``../../runs/x`` from
    ``configs/train``), so that what is recorded from a config names no folder of this
    machine; other values unchanged."""
    if isinstance(data, dict):
        return {k: portable_paths(v, base) for k, v in data.items()}
    if isinstance(data, list | tuple):
        return [portable_paths(v, base) for v in data]
    if isinstance(data, str) and os.path.isabs(data):
        try:
            return Path(os.path.relpath(data, Path(base).absolute())).as_posix()
        except ValueError:  # another drive (Windows): no relative form
            return data
    return data


def cli_path(path: Path | str | None) -> str | None:
    """A command-line path as an absolute string (relative to the working directory), ready to
    override a config field without being read relative to the config file; None stays None."""
    return None if path is None else str(resolve_path(None, path))


def _from_config_dir(value: str, info: ValidationInfo) -> str:
    base = (info.context or {}).get(BASE_KEY)
    if base is None:  # built in Python, not read from a file: as given
        return value
    return str(resolve_path(base, value))


#: A file or folder path, or a glob (``runs/straight-*``), in a config: relative to the config
#: file when read from one.
ConfigPath = Annotated[str, AfterValidator(_from_config_dir)]


def shipped_trajectory(name: str) -> Path:
    """The shipped drive config of manoeuvre ``name`` (straight, circular, bow); a name with
    a folder or suffix gives a path that does not exist."""
    if not name.isidentifier():
        return SHIPPED_TRAJECTORIES / "<none>"
    return SHIPPED_TRAJECTORIES / f"{name}.yaml"
