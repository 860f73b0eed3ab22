"""The one robot interface the drive loop uses; backends: in-process simulator, serial links.

The drive loop and the estimators never know whether the bytes came from a Pioneer or the
simulator: they see :class:`Observation` objects, one per robot cycle (a SIP cycle, 100 ms on a
Pioneer), and send body-velocity commands.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

from ssmr_cli.model.geometry import RobotProfile
from ssmr_cli.types import Observation


@dataclass(frozen=True, slots=True)
class Simulation:
    """What a simulated robot is: the terrain preset, the seed and the vehicle model in use
    (run.yaml and the run's name take terrain and seed from here)."""

    terrain: str
    seed: int
    model: str


@runtime_checkable
class Robot(Protocol):
    """A robot backend. ``open`` connects (handshake, enable motors) and returns the first
    observation; ``step`` waits for (or, in a simulator, computes) the next cycle; ``command``
    sets the body velocity to hold until the next command; ``stop`` commands zero velocity
    and must be safe to call at any time, repeatedly; ``close`` disables motors and releases
    the links, and is idempotent.

    What a simulated robot adds: ``simulation`` says which (None for a real robot), each of its
    observations carries ``truth``, and ``actual_slip`` the s_v and sigma_v acting now (Eqs.
    10-15; None for a real robot, which has no velocity reference)."""

    profile: RobotProfile
    cycle_s: float
    simulation: Simulation | None

    def open(self) -> Observation: ...

    def step(self) -> Observation: ...

    def command(self, v_mps: float, w_radps: float) -> None: ...

    def stop(self) -> None: ...

    def close(self) -> None: ...

    def actual_slip(self) -> tuple[float, float] | None: ...

    def stats(self) -> dict[str, Any]:
        """Counters for run.yaml (packets received/dropped, resyncs, ...)."""
        ...
