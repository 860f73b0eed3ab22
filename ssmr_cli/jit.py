"""What the compiled (numba) parts of the package share: their jit options, the one rule of
their on-disk cache, and their warm-up (compile on first use after install, else load numba's
on-disk cache, before a run starts). The simulator's kernels keep their own warm-up registry
(ssmr_cli.sim.physics_kernels), not their own cache rule.

The cache rule (:func:`njit`): numba keys a cached function by the (mtime, size) of the one
source file that defines it, so a compiled caller whose compiled callee lives in another module
(``wrap_angle`` of ssmr_cli.model.kinematics inside the drive's cycle, the firmware's
``encoder_speed`` inside it, ...) would keep running the old callee after that module changed.
Every function compiled through :func:`njit` is keyed instead by a digest of the source of
every module of its top-level package (and numba's own stamp): any change to any module drops
every cached function of the package, so no cached code can ever be stale. A package compiled
by hand (a developer's edit) then recompiles once; an installed one never changes.

A cached function loads without numba's compiler registries (:func:`_load_without_registries`):
the machine code needs numba's runtime, not the typing and lowering tables a compile needs,
and numba installs those itself before anything compiles.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.abc
import os
import sys
import time
import types
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, TypeVar

import numba as nb
from numba.core.caching import NullCache


class _NoScipy(importlib.abc.MetaPathFinder):
    """A finder that refuses scipy's modules (in place only inside :func:`_import_array_maths`)."""

    def find_spec(self, name: str, path: Any = None, target: Any = None) -> None:
        if name == "scipy" or name.startswith("scipy."):
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)
        return None


def _import_array_maths() -> None:
    """Import numba's array maths (``numba.np.arraymath``) with scipy hidden from it.

    numba imports that module on the first compile or cache load of any function, and at
    its import it probes for a BLAS by importing ``scipy.linalg`` (about 0.4 CPU s, every
    process, before its first drive), only to choose how ``np.correlate`` and
    ``np.convolve`` take inner products (a loop without a BLAS). No compiled function of the
    package calls those or any other BLAS routine, and numba's ``np.dot`` and
    ``np.linalg`` import scipy themselves when a function that uses them compiles, so hiding
    scipy from the probe changes no compiled code of the package and breaks none of anyone
    else's. Where ``scipy.linalg`` is imported already, the probe costs nothing and runs as
    numba wrote it."""
    if "numba.np.arraymath" in sys.modules:
        return
    if "scipy.linalg" in sys.modules:
        import numba.np.arraymath
        return
    finder = _NoScipy()
    sys.meta_path.insert(0, finder)
    try:
        import numba.np.arraymath  # noqa: F401
    finally:
        sys.meta_path.remove(finder)


_import_array_maths()

#: no fastmath (IEEE arithmetic in the Python function's order: the compiled function gives
#: its Python reference's floats bit for bit), the compile cached on disk, no GIL held, no
#: ZeroDivisionError checks (the callers' denominators are bounded away from zero)
JIT: dict[str, Any] = {"cache": True, "nogil": True, "error_model": "numpy"}


F = TypeVar("F", bound=Callable[..., Any])


@functools.cache
def package_digest(package: str) -> str:
    """SHA-256 of every ``*.py`` file (relative path and bytes) of the top-level package or
    module ``package`` as imported (the digest of the code a compiled function can reach)."""
    mod = sys.modules[package]
    paths = list(getattr(mod, "__path__", ()))
    digest = hashlib.sha256()
    if paths:
        for root in map(Path, paths):
            for f in sorted(root.rglob("*.py")):
                digest.update(f.relative_to(root).as_posix().encode() + b"\0")
                digest.update(f.read_bytes() + b"\0")
    elif getattr(mod, "__file__", None):
        digest.update(Path(mod.__file__ or "").read_bytes())
    return digest.hexdigest()


def key_cache(dispatcher: Any) -> Any:
    """Key ``dispatcher``'s on-disk cache by :func:`package_digest` of its function's
    top-level package beside numba's own stamp (see the module's docstring), and let it load
    without numba's compiler registries (:func:`_load_without_registries`); the dispatcher
    is returned. If numba's cache internals are not the ones this relies on, the dispatcher's
    disk cache is turned off (a compile every process, never stale code)."""
    cache = getattr(dispatcher, "_cache", None)
    cache_file = getattr(cache, "_cache_file", None)
    if cache is None or isinstance(cache, NullCache):
        return dispatcher
    if cache_file is None or not hasattr(cache_file, "_source_stamp"):
        dispatcher._cache = NullCache()
        return dispatcher
    package = dispatcher.py_func.__module__.partition(".")[0]
    cache_file._source_stamp = ("ssmr-package-digest", package_digest(package),
                                cache_file._source_stamp)
    if _LAZY_LOAD:
        cache.load_overload = types.MethodType(_load_without_registries, cache)
    return dispatcher


def _lazy_load_possible() -> bool:
    """Whether numba's cache and runtime have the internals :func:`_load_without_registries`
    calls (else each cached function loads as numba loads it)."""
    from numba.core.caching import Cache
    from numba.core.runtime import rtsys

    return (callable(getattr(rtsys, "initialize", None))
            and all(callable(getattr(Cache, n, None))
                    for n in ("load_overload", "_load_overload",
                              "_guard_against_spurious_io_errors")))


_LAZY_LOAD = _lazy_load_possible()


def _load_without_registries(cache: Any, sig: Any, target_context: Any) -> Any:
    """numba's ``Cache.load_overload`` without its first step, ``target_context.refresh()``.

    That refresh makes the context ready to compile: it imports some thirty of numba's
    implementation modules (lists, sets, dicts, strings, linalg, random generators,
    polynomials, datetimes, jitclasses, ...) and installs their typing and lowering
    registries, about 0.2 CPU s in every process before its first drive. A function loaded
    from the disk cache is machine code already: its callees are linked into it, and what it
    needs at run time is numba's runtime (NRT: memory management, whose compiled helpers
    the loaded code links against), which is initialised here as the refresh would. Nothing
    is lost: numba refreshes both contexts itself when anything compiles (its compiler's
    constructor calls ``refresh()`` on them), so a later compile, of a function of this
    package or of anyone's, finds them as it always did."""
    from numba.core.runtime import rtsys

    rtsys.initialize(target_context)
    with cache._guard_against_spurious_io_errors():
        return cache._load_overload(sig, target_context)
    return None  # numba's guard swallowed an I/O error: no cached version (a compile)


def njit(fn: F | None = None, /, **options: Any) -> Any:
    """``numba.njit`` with :data:`JIT`'s options (``options`` override them), its disk cache
    keyed by :func:`key_cache`: as a decorator (``@njit``, ``@njit(boundscheck=False)``) or
    a call (``njit(reference_function)``, the compiled twin of a Python reference). The one
    way the package compiles a function."""
    opts = {**JIT, **options}

    def compile_(f: F) -> F:
        dispatcher = nb.njit(**opts)(f)
        return key_cache(dispatcher) if opts.get("cache") else dispatcher

    return compile_(fn) if fn is not None else compile_


#: every compiled twin of a Python reference function (:func:`twin`), by the reference's
#: dotted name: (reference, compiled). tests/test_twins.py checks each pair bit for bit.
TWINS: dict[str, tuple[Callable[..., Any], Any]] = {}


def twin(reference: F, /, **options: Any) -> F:
    """``njit(reference)``: the compiled twin of a readable Python function that the compiled
    code runs in its place (no fastmath: the same floats), registered in :data:`TWINS` so the
    one parametrised test checks every pair."""
    compiled = njit(reference, **options)
    TWINS[f"{reference.__module__}.{reference.__qualname__}"] = (reference, compiled)
    return compiled


def kernel_twin(kernel: Any) -> Any:
    """Register the compiled ``kernel`` in :data:`TWINS` with its own source run by CPython
    as its reference (``kernel.py_func``; the compiled functions it calls stay compiled):
    for a kernel whose readable reference is a class's methods, not one function (the
    simulator's models: tests/sim/test_physics_kernels.py compares the kernels with those),
    this pair checks that the compile keeps CPython's floats and writes. Returns
    ``kernel``."""
    reference = kernel.py_func
    TWINS[f"{reference.__module__}.{reference.__qualname__}"] = (reference, kernel)
    return kernel


def in_disk_cache(dispatcher: Any) -> bool:
    """Whether numba's on-disk cache holds a compiled version of ``dispatcher`` (best effort:
    numba has no public API for it; a False only means the caller announces a compile)."""
    try:
        cache_file = dispatcher._cache._cache_file
        index = cache_file._index_path
    except AttributeError:
        return False
    # an index of another stamp (stale: the package changed) is as good as none
    return bool(os.path.exists(index)) and bool(cache_file._load_index())


#: a compiled function, a call of it on scratch data, and what it is (for the first-use notice)
Jitted = tuple[Any, Callable[[], object], str]


def warm_up(jitted: list[Jitted], notify: Callable[[str], None] | None = None) -> float:
    """Compile or load each function (by its scratch call), once per process. When some are
    due to compile (not in numba's disk cache), ``notify`` is told what compiles as it
    goes, with the time so far (:func:`compiling`); loading the cache says nothing. Returns
    the seconds it took (0.0 when all were done already)."""
    todo = [j for j in jitted if not j[0].signatures]
    if not todo:
        return 0.0
    if notify is None or all(in_disk_cache(disp) for disp, _, _ in todo):
        t0 = time.perf_counter()
        for _, sample, _ in todo:
            sample()
        return time.perf_counter() - t0
    return compiling([(what, sample) for _, sample, what in todo], notify)


def compiling(steps: Sequence[tuple[str, Callable[[], object]]],
              notify: Callable[[str], None]) -> float:
    """Run each ``(what, scratch call)`` of a first-use compile, telling ``notify`` before
    each what compiles and the seconds elapsed so far, and after the last how long it all
    took (no estimate: a loaded or slower machine takes longer). Returns the seconds."""
    t0 = time.perf_counter()
    n = len(steps)
    for i, (what, sample) in enumerate(steps, start=1):
        notify(f"compiling {what} ({i}/{n}, {time.perf_counter() - t0:.0f} s so far; "
               "first use after install, cached afterwards)")
        sample()
    took = time.perf_counter() - t0
    notify(f"compiled in {took:.0f} s; later runs load it from numba's cache")
    return took
