"""The clock that paces the server simulation: lock-step ticks of ``tick_s`` in real time.

The simulation never advances by wall-clock differences: each tick is exactly ``tick_s`` of
simulated time, and the clock only says *when* (in wall time) the next tick is due. When the
host falls behind (a stalled process), the due ticks run back to back, so the simulated
trajectory does not depend on scheduling; :attr:`RealTimeClock.max_lag_s` records how far
behind it got.
"""

from __future__ import annotations

import time
from collections.abc import Callable


class RealTimeClock:
    """Ticks every ``tick_s`` seconds of ``now()`` (monotonic), starting at :meth:`restart`."""

    def __init__(self, tick_s: float = 0.01, now: Callable[[], float] = time.monotonic) -> None:
        if tick_s <= 0:
            raise ValueError(f"tick_s must be positive, got {tick_s}")
        self.tick_s = tick_s
        self.now = now
        self.ticks = 0
        self.max_lag_s = 0.0
        self._t0 = now()

    def restart(self) -> None:
        """Put tick 0 at the current instant (the next tick is due ``tick_s`` from now)."""
        self._t0 = self.now()
        self.ticks = 0

    def next_due(self) -> float:
        """``now()`` value at which the next tick is due."""
        return self._t0 + (self.ticks + 1) * self.tick_s

    def time_to_next(self) -> float:
        """Seconds until the next tick is due (0 when it is already due)."""
        return max(0.0, self.next_due() - self.now())

    def take_due(self) -> bool:
        """True (and count the tick) when the next tick is due."""
        now = self.now()
        due = self.next_due()
        if now < due:
            return False
        self.max_lag_s = max(self.max_lag_s, now - due)
        self.ticks += 1
        return True
