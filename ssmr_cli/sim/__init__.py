"""The built-in simulated Pioneer 3-AT: vehicle models, terrain, sensors (and byte servers)."""

from __future__ import annotations

from typing import Any

from ssmr_cli.sim.physics import PhysicsSim
from ssmr_cli.sim.vehicle import VehicleLevelSim

#: Vehicle models selectable by ``sim://TERRAIN?model=NAME``.
MODELS: dict[str, Any] = {"vehicle": VehicleLevelSim, "physics": PhysicsSim}
#: The model of ``sim://TERRAIN`` without ``model=``: the wheel-terrain physics, whose slip and
#: skid emerge from forces (the vehicle-level model imposes them as random processes).
DEFAULT_MODEL = "physics"
