"""The built-in simulated Pioneer 3-AT: vehicle models, terrain, sensors (and byte servers)."""

from __future__ import annotations

from typing import Any

from ssmr_cli.sim.physics import PhysicsSim
from ssmr_cli.sim.vehicle import VehicleLevelSim

#: Vehicle models selectable by ``sim://TERRAIN?model=NAME``.
MODELS: dict[str, Any] = {"vehicle": VehicleLevelSim, "physics": PhysicsSim}
