"""The ``ssmr`` console script. Its start-up (importing the commands and what they need,
about a second) happens here, where a Ctrl-C meanwhile ends the command with one line and
exit code 130 instead of a traceback of whatever module was being imported."""

from __future__ import annotations

import sys

#: what a Ctrl-C before the command started says (nothing was read or written yet)
INTERRUPTED_AT_START = "interrupted (Ctrl-C) before the command started; nothing was done"


def main() -> None:
    try:
        from ssmr_cli.cli.main import main as run
    except KeyboardInterrupt:
        print(INTERRUPTED_AT_START, file=sys.stderr)
        raise SystemExit(130) from None
    run()
