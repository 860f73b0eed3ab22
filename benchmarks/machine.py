"""What the benchmarks print about the machine they ran on (shared by the bench_* scripts,
which are run as ``python benchmarks/bench_X.py``, so this module is importable beside them);
``python benchmarks/machine.py`` prints it. Defined once, in the package (the reproduce report
says the same)."""

from __future__ import annotations

from ssmr_cli.analysis.reproduction import cpu_name, machine_line

__all__ = ["cpu_name", "machine_line"]

if __name__ == "__main__":
    print(machine_line())
