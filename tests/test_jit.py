"""ssmr_cli.jit: the drive's compiled parts are warmed up once per process, and a compile is
announced in one line naming what compiles."""

from __future__ import annotations

import importlib
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import numba as nb
import pytest

from ssmr_cli import jit

ROOT = Path(__file__).resolve().parents[1]


def test_a_compile_is_announced_once_in_one_line() -> None:
    f = nb.njit(lambda x: x + 1.0)  # not cached on disk: a compile is due
    g = nb.njit(lambda x: x * 2.0)
    said: list[str] = []
    todo: list[jit.Jitted] = [(f, lambda: f(1.0), "f"), (g, lambda: g(1.0), "g")]
    assert jit.warm_up(todo, said.append) > 0.0
    # what compiles as it goes, the time so far, and at the end how long it took
    assert [re.sub(r"\d+ s", "N s", line) for line in said] == [
        "compiling f (1/2, N s so far; first use after install, cached afterwards)",
        "compiling g (2/2, N s so far; first use after install, cached afterwards)",
        "compiled in N s; later runs load it from numba's cache"]
    assert jit.warm_up(todo, said.append) == 0.0 and len(said) == 3  # once per process


def test_the_progress_tells_the_elapsed_time_not_an_estimate() -> None:
    said: list[str] = []
    ticks = iter([0.0, 0.0, 7.2, 9.6])
    import time as time_module

    real = time_module.perf_counter
    try:
        time_module.perf_counter = lambda: next(ticks)  # type: ignore[assignment]
        took = jit.compiling([("a", lambda: None), ("b", lambda: None)], said.append)
    finally:
        time_module.perf_counter = real  # type: ignore[assignment]
    assert took == 9.6
    assert said == [
        "compiling a (1/2, 0 s so far; first use after install, cached afterwards)",
        "compiling b (2/2, 7 s so far; first use after install, cached afterwards)",
        "compiled in 10 s; later runs load it from numba's cache"]


def test_the_drive_kernels_are_in_the_disk_cache_once_warmed() -> None:
    from ssmr_cli.drive import loop

    loop.warm_up()
    said: list[str] = []
    assert loop.warm_up(said.append) == 0.0 and said == []
    from ssmr_cli.control import smc
    from ssmr_cli.model import trajectory
    from ssmr_cli.runs import rowformat

    assert all(jit.in_disk_cache(j[0]) for j in (smc.JITTED, trajectory.JITTED, rowformat.JITTED))


_CALLER = '''
import numba as nb

from ssmr_cli import jit

from . import callee

bump = jit.njit(callee.bump)  # the compiled twin of another module's function


@jit.njit
def twice(x):
    return bump(x) * 2.0


# the same pair under numba's own rule (only this file's stamp): the hazard the rule removes
plain_bump = nb.njit(cache=True)(callee.bump)


@nb.njit(cache=True)
def plain_twice(x):
    return plain_bump(x) * 2.0
'''

_RUN = '''
import sys
sys.path.insert(0, sys.argv[1])
from stalepair import caller
print(caller.twice(1.0), caller.plain_twice(1.0), sum(caller.twice.stats.cache_hits.values()))
'''


def _run_pair(root: Path) -> tuple[float, float, int]:
    out = subprocess.run([sys.executable, "-c", _RUN, str(root)], capture_output=True,
                         text=True, check=True, timeout=300).stdout.split()
    return float(out[0]), float(out[1]), int(out[2])


def test_a_changed_callee_in_another_module_is_seen_through_a_cached_caller(
        tmp_path: Path) -> None:
    """A fresh process (numba's disk cache, not the process's) after the callee's module
    changed runs the new callee: the cache is keyed by the whole package's source."""
    pkg = tmp_path / "stalepair"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "callee.py").write_text("def bump(x):\n    return x + 1.0\n")
    (pkg / "caller.py").write_text(_CALLER)
    assert _run_pair(tmp_path) == (4.0, 4.0, 0)  # compiled, saved
    assert _run_pair(tmp_path) == (4.0, 4.0, 1)  # loaded from the disk cache
    (pkg / "callee.py").write_text("def bump(x):\n    return x + 2.0\n")
    twice, plain, hits = _run_pair(tmp_path)
    assert (twice, hits) == (6.0, 0)  # recompiled with the new callee
    # the control: numba's rule alone loads the caller with the old callee compiled in (if a
    # numba release fixes this, the control fails and the rule could be dropped)
    assert plain == 4.0
    assert _run_pair(tmp_path)[::2] == (6.0, 1)  # and cached again


def test_every_compiled_function_of_the_package_takes_the_one_cache_rule() -> None:
    """No module compiles with numba directly: ``jit.njit`` is the one way (its cache key)."""
    direct = re.compile(r"\b(nb|numba)\.(njit|jit)\b|from numba import .*\bn?jit\b")
    package = Path(jit.__file__).parent
    offenders = [f"{p.relative_to(package)}:{i}" for p in sorted(package.rglob("*.py"))
                 for i, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1)
                 if direct.search(line) and p.name != "jit.py"]
    assert offenders == []


def test_the_package_digest_follows_every_module(tmp_path: Path,
                                                monkeypatch: pytest.MonkeyPatch) -> None:
    """Any module's change (a plain Python one too: compiled twins are made of them) changes
    the key; the package's compiled functions carry it."""
    pkg = tmp_path / "digestpkg"
    (pkg / "sub").mkdir(parents=True)
    for f in ("__init__.py", "a.py", "sub/__init__.py", "sub/b.py"):
        (pkg / f).write_text("x = 1\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    importlib.import_module("digestpkg")
    seen = set()
    for f in ("a.py", "sub/b.py"):
        jit.package_digest.cache_clear()
        seen.add(jit.package_digest("digestpkg"))
        (pkg / f).write_text("x = 2\n")
    jit.package_digest.cache_clear()
    seen.add(jit.package_digest("digestpkg"))
    assert len(seen) == 3
    from ssmr_cli.control import smc

    stamp = smc._smc_law_compiled._cache._cache_file._source_stamp
    assert stamp[:2] == ("ssmr-package-digest", jit.package_digest("ssmr_cli"))


def test_a_stale_index_is_not_in_the_disk_cache(tmp_path: Path) -> None:
    """An index written under another package digest (the package changed since) does not
    count as cached: the first-use notice is told a compile is due."""
    f = jit.njit(_double)
    assert f(2.0) == 4.0 and jit.in_disk_cache(f)
    cache_file = f._cache._cache_file
    stamp = cache_file._source_stamp
    cache_file._source_stamp = ("ssmr-package-digest", "0" * 64, stamp[2])
    try:
        assert not jit.in_disk_cache(f)
    finally:
        cache_file._source_stamp = stamp


def _double(x: float) -> float:
    return 2.0 * x


ROOT = Path(jit.__file__).resolve().parent.parent
#: the most positional arguments a compiled function takes (the rest travel in named records)
MAX_ARGS = 6
#: compiled functions whose integer-literal subscripts are not record offsets: the LSTM
#: engine's op interpreter (ssmr_cli.estimation.kernels) and sequential reads of a stream
_LITERAL_OK = re.compile(r"^(noise\[pos \+ \d\]|slip_noise\[slip_pos \+ \d\]|\w+\.shape\[0\]|"
                         r"\w+\[[ik] [+-] 1(, \w+)?\]|\w+\[n - 1.*)$")


def _compiled_functions() -> list[tuple[str, Any]]:
    """Every function of the package that runs compiled: decorated with ``jit.njit`` or
    ``register_jitable``, or compiled by ``jit.twin``/``jit.njit``/``jit.kernel_twin`` call
    (by the called function's name), as (file:line name, its ast node)."""
    import ast

    files = sorted((ROOT / "ssmr_cli").rglob("*.py"))
    trees = {f: ast.parse(f.read_text(encoding="utf-8")) for f in files}
    by_call: set[str] = set()
    for tree in trees.values():
        for n in ast.walk(tree):
            if (isinstance(n, ast.Call) and isinstance(n.func, ast.Attribute | ast.Name)
                    and getattr(n.func, "attr", getattr(n.func, "id", "")) in (
                        "twin", "njit", "kernel_twin") and n.args
                    and isinstance(n.args[0], ast.Attribute | ast.Name)):
                a = n.args[0]
                by_call.add(a.attr if isinstance(a, ast.Attribute) else a.id)
    out = []
    for f, tree in trees.items():
        for n in tree.body:  # module-level functions (a method is never compiled)
            if not isinstance(n, ast.FunctionDef):
                continue
            decos = [ast.unparse(d) for d in n.decorator_list]
            if n.name in by_call or any("njit" in d or "register_jitable" in d for d in decos):
                out.append((f"{f.relative_to(ROOT)}:{n.lineno} {n.name}", n))
    return out


def test_no_compiled_function_takes_more_than_a_handful_of_positional_arguments() -> None:
    found = _compiled_functions()
    assert len(found) > 40  # the scan sees the package's compiled code
    many = [(where, len(n.args.args)) for where, n in found if len(n.args.args) > MAX_ARGS]
    assert not many, many


def test_no_compiled_function_indexes_a_record_by_a_number() -> None:
    """The compiled cycle and the simulator's kernels index their arrays by named constants:
    a literal offset (``obs[6]``, ``row[a + 1]``) is the bug a layout change cannot catch."""
    import ast

    bad = []
    for where, fn in _compiled_functions():
        if not where.startswith(("ssmr_cli/sim/", "ssmr_cli/drive/", "ssmr_cli/control/",
                                 "ssmr_cli/model/")):
            continue
        for n in ast.walk(fn):
            if isinstance(n, ast.Subscript) and any(
                    isinstance(c, ast.Constant) and type(c.value) is int
                    for c in ast.walk(n.slice)):
                text = ast.unparse(n)
                if not _LITERAL_OK.match(text):
                    bad.append(f"{where}: {text}")
    assert not bad, "\n".join(bad)


_PROBE = """
import sys
{first}
import ssmr_cli.jit
import numba.np.arraymath as arraymath
print(arraymath._HAVE_BLAS, "scipy.linalg" in sys.modules)
import numba
import numpy as np

@numba.njit(cache=False)
def product(a, b):
    return np.dot(a, b)

a = np.arange(6.0).reshape(2, 3)
b = np.arange(12.0).reshape(3, 4)
print(bool((product(a, b) == a @ b).all()))
"""


@pytest.mark.parametrize(("first", "probed"), [("", False), ("import scipy.linalg", True)])
def test_numbas_blas_probe_does_not_import_scipy_and_blas_still_works(first: str,
                                                                      probed: bool) -> None:
    """Importing ssmr_cli.jit imports numba's array maths with scipy hidden from its BLAS
    probe (no scipy.linalg import, ~0.4 CPU s); where scipy.linalg is imported already the
    probe runs as numba wrote it. Either way a compiled np.dot still gets its BLAS (numba
    imports scipy for it when such a function compiles) and numpy's product."""
    out = subprocess.run([sys.executable, "-c", _PROBE.format(first=first)],
                         capture_output=True, text=True, timeout=300, check=True)
    probe, same = out.stdout.split("\n")[:2]
    assert probe == f"{probed} {probed}"  # _HAVE_BLAS, and scipy.linalg imported by then
    assert same == "True"  # ... np.dot compiled, with numpy's product


_LAZY = """
import sys
from pathlib import Path

from ssmr_cli.config.drive import DriveConfig
from ssmr_cli.config.loader import load_config
from ssmr_cli.drive.loop import drive

root, out = Path(sys.argv[1]), sys.argv[2]
logs = []
for compiled in (True, False):  # the compiled cycles first: all loaded from the disk cache
    cfg = load_config(root / "trajectories" / "bow.yaml", DriveConfig, {
        "robot.url": "sim://grass", "seed": 1, "manoeuvre.duration_s": 20.0,
        "controller.kind": "smc-ss", "controller.estimator.kind": "oracle",
        "output_dir": out, "name": f"c{compiled}"})
    logs.append((drive(cfg, compiled_cycle=compiled).path / "log.csv").read_bytes())
    if compiled:
        print("numba.typed.typedlist" in sys.modules, "numba.cpython.setobj" in sys.modules)
print(logs[0] == logs[1])
import numba

@numba.njit(cache=False)
def members(xs):
    return len(set(xs))  # a compile that needs the set implementations

print(members((1.0, 2.0, 1.0)))
"""


def test_cached_kernels_load_without_numbas_compiler_registries(tmp_path: Path) -> None:
    """A fresh process loads the drive's kernels from the disk cache without numba's
    compiler registries (its set, list, dict... implementations never imported), and they
    drive the same log, byte for byte, as the per-cycle loop; a compile afterwards finds
    them (numba refreshes its contexts when it compiles)."""
    from ssmr_cli.drive import loop
    from ssmr_cli.sim import physics_kernels

    loop.warm_up()  # in the disk cache, so the child only loads them
    physics_kernels.warm_up()
    assert jit._LAZY_LOAD
    out = subprocess.run([sys.executable, "-c", _LAZY, str(ROOT), str(tmp_path)],
                         capture_output=True, text=True, timeout=600, check=True)
    assert out.stdout.split("\n")[:3] == ["False False", "True", "2"]
