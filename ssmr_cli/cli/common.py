"""Shared CLI plumbing: turning SsmrError into a message and an exit code."""

from __future__ import annotations

import sys
from collections.abc import Iterator
from contextlib import contextmanager

import typer

from ssmr_cli.errors import SsmrError


@contextmanager
def cli_errors() -> Iterator[None]:
    """Print an SsmrError as ``error: message`` on stderr and exit with its code."""
    try:
        yield
    except SsmrError as exc:
        print(f"error: {exc}", file=sys.stderr)
        raise typer.Exit(code=exc.exit_code) from None
