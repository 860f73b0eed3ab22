"""What the benchmarks print about the machine they ran on (shared by the bench_* scripts,
which are run as ``python benchmarks/bench_X.py``, so this module is importable beside them)."""

from __future__ import annotations

import os
import platform
from pathlib import Path


def cpu_name() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown"


def machine_line() -> str:
    return f"machine: {os.cpu_count()} cores, {cpu_name()}, Python {platform.python_version()}"
