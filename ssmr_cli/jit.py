"""What the compiled (numba) parts of the drive share: their jit options and their warm-up
(compile on first use after install, else load numba's on-disk cache, before a run starts).
The simulator's kernels keep their own registry (ssmr_cli.sim.physics_kernels)."""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from typing import Any

#: no fastmath (IEEE arithmetic in the Python function's order: the compiled function gives
#: its Python reference's floats bit for bit), the compile cached on disk, no GIL held, no
#: ZeroDivisionError checks (the callers' denominators are bounded away from zero)
JIT: dict[str, Any] = {"cache": True, "nogil": True, "error_model": "numpy"}


def in_disk_cache(dispatcher: Any) -> bool:
    """Whether numba's on-disk cache holds a compiled version of ``dispatcher`` (best effort:
    numba has no public API for it; a False only means the caller announces a compile)."""
    try:
        index = dispatcher._cache._cache_file._index_path
    except AttributeError:
        return False
    return bool(os.path.exists(index))


def warm_up(
    dispatcher: Any, sample: Callable[[], object], what: str,
    notify: Callable[[str], None] | None = None,
) -> float:
    """Compile or load ``dispatcher`` by calling ``sample`` (a call on scratch data), once per
    process; ``notify`` is told first when a compile is due (``what``: what compiles).
    Returns the seconds it took (0.0 when already done)."""
    if dispatcher.signatures:
        return 0.0
    if notify is not None and not in_disk_cache(dispatcher):
        notify(f"compiling {what} (first use after install, a few seconds; cached afterwards)")
    t0 = time.perf_counter()
    sample()
    return time.perf_counter() - t0
