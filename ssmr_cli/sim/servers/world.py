"""SimWorld: the simulated Pioneer 3-AT that the ARCOS, Xsens and u-blox servers share.

A robot *session* starts when a client OPENs the ARCOS connection: the vehicle model
(``MODELS[model]`` on ``PRESETS[terrain]``, seeded) is created afresh at simulated time 0, so
every session reproduces the in-process simulator (``sim://TERRAIN?seed=N``) for the same seed.
The session advances one ``dt_s`` (10 ms) step per :meth:`step`; the sensors ride on the robot,
so IMU samples and GPS fixes exist only while a session runs. The session ends with CLOSE or
when the robot client disconnects.

Watchdog (ARCOS CONFIG ``watchdog``, 2000 ms): when no command at all has arrived for
``watchdog_s`` of simulated time, the motors are commanded to zero until the next motion
command.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from ssmr_cli.model.geometry import PIONEER_3AT, RobotProfile
from ssmr_cli.sim import DEFAULT_MODEL
from ssmr_cli.sim.firmware import Firmware, FirmwareParams, FirmwareReport
from ssmr_cli.sim.terrain import PRESETS
from ssmr_cli.types import GpsFix, ImuSample, TruthState


class VehicleModel(Protocol):
    """What the servers use of a vehicle model (``ssmr_cli.sim.MODELS``)."""

    dt_s: float
    #: (left, right) distance the wheels have rolled, m
    wheel_travel: list[float]

    def command(self, v_mps: float, w_radps: float) -> None: ...

    def advance(self, duration_s: float) -> None: ...

    def drain_imu(self) -> list[ImuSample]: ...

    def drain_gps(self) -> list[GpsFix]: ...

    firmware: Firmware

    def firmware_report(self) -> FirmwareReport: ...

    def truth(self) -> TruthState: ...


@dataclass(frozen=True, slots=True)
class TickOutput:
    """What one step produced: the sensor samples that fell due, and whether a SIP is due."""

    t_s: float
    imu: list[ImuSample]
    gps: list[tuple[GpsFix, TruthState]]
    sip_due: bool


class SimWorld:
    """The shared simulated robot; ``sip_every`` steps per SIP (10 x 10 ms = 100 ms)."""

    def __init__(
        self,
        terrain: str = "grass",
        seed: int = 0,
        model: str = DEFAULT_MODEL,
        profile: RobotProfile = PIONEER_3AT,
        *,
        sip_every: int = 10,
        watchdog_s: float = 2.0,
        firmware: FirmwareParams | None = None,
    ) -> None:
        from ssmr_cli.sim import MODELS

        if terrain not in PRESETS:
            raise ValueError(f"unknown terrain {terrain!r}; expected one of {sorted(PRESETS)}")
        if model not in MODELS:
            raise ValueError(f"unknown model {model!r}; expected one of {sorted(MODELS)}")
        self.terrain, self.seed, self.model, self.profile = terrain, seed, model, profile
        self._dt = float(MODELS[model].dt_s)
        # compile or load the model's kernels now, not when a client's session starts (a
        # second's stall there would read as a lost link)
        MODELS[model].warm_up()
        #: the simulated firmware's conventions (``ssmr sim``'s ``firmware:`` section)
        self.firmware = firmware or FirmwareParams()
        self.sip_every = sip_every
        self.watchdog_s = watchdog_s
        self.sim: VehicleModel | None = None
        self.sessions = 0
        self.k = 0
        self.motors = False
        self.watchdog_tripped = False
        self.watchdog_trips = 0
        self._v = 0.0
        self._w = 0.0
        self._last_command_s = 0.0

    # -- session -------------------------------------------------------------------------
    @property
    def active(self) -> bool:
        return self.sim is not None

    @property
    def t_s(self) -> float:
        """Simulated time of the running session, s."""
        return self.k * self._dt

    def start_session(self) -> None:
        from ssmr_cli.sim import MODELS

        self.sim = MODELS[self.model](
            PRESETS[self.terrain], self.seed, profile=self.profile, firmware=self.firmware
        )
        self.sessions += 1
        self.k = 0
        self.motors = False
        self.watchdog_tripped = False
        self._v = self._w = 0.0
        self._last_command_s = 0.0

    def end_session(self) -> None:
        self.sim = None
        self.motors = False

    # -- commands (from the ARCOS server) -------------------------------------------------
    def touch(self) -> None:
        """Any command arrived: feeds the watchdog."""
        self._last_command_s = self.t_s

    def set_motors(self, enabled: bool) -> None:
        self.motors = enabled
        self._apply()

    def set_velocity(self, v_mps: float, w_radps: float) -> None:
        """The body velocity the firmware holds (VEL/RVEL, or VEL2 turned into v, w)."""
        self._v, self._w = v_mps, w_radps
        self.watchdog_tripped = False
        self._apply()

    def body_of_wheels(self, left_mps: float, right_mps: float) -> tuple[float, float]:
        """VEL2's wheel speeds as the body command the firmware turns back into them."""
        if self.sim is None:
            return 0.0, 0.0
        return self.sim.firmware.body_of_wheels(left_mps, right_mps)

    def _apply(self) -> None:
        if self.sim is None:
            return
        run = self.motors and not self.watchdog_tripped
        self.sim.command(self._v if run else 0.0, self._w if run else 0.0)

    def reset_odometry(self) -> None:
        """SETO: the reported odometry restarts at (0, 0, 0) from the current pose."""
        if self.sim is not None:
            left, right = self.sim.wheel_travel
            self.sim.firmware.reset_odometry((left, right))

    # -- stepping --------------------------------------------------------------------------
    def step(self) -> TickOutput:
        """Advance one step (only while a session runs) and collect what fell due."""
        sim = self.sim
        if sim is None:
            return TickOutput(0.0, [], [], False)
        if (
            not self.watchdog_tripped
            and (self._v or self._w)
            and self.t_s - self._last_command_s >= self.watchdog_s - 1e-9
        ):
            self.watchdog_tripped = True
            self.watchdog_trips += 1
            self._apply()
        sim.advance(sim.dt_s)
        self.k += 1
        imu = sim.drain_imu()
        fixes = sim.drain_gps()
        truth = sim.truth()
        return TickOutput(self.t_s, imu, [(f, truth) for f in fixes], self.k % self.sip_every == 0)

    # -- what a SIP reports --------------------------------------------------------------------
    def robot_state(self) -> FirmwareReport | None:
        """The firmware's report for a SIP (odometry since SETO, wheel speeds, rotation;
        :meth:`ssmr_cli.sim.firmware.Firmware.report`), None without a session. Reads the
        encoders once (each read draws encoder noise, as the in-process backend's one read per
        cycle does)."""
        if self.sim is None:
            return None
        return self.sim.firmware_report()

    def encoder_counts(self, ticks_per_mm: float) -> tuple[int, int]:
        """(left, right) raw encoder counts of the session: each side's rolled distance in
        ticks, wrapped to int32 as a firmware counter wraps."""
        if self.sim is None:
            return 0, 0

        def wrap(travel_m: float) -> int:
            return (round(travel_m * 1000.0 * ticks_per_mm) + 2**31) % 2**32 - 2**31

        left, right = self.sim.wheel_travel
        return wrap(left), wrap(right)

    def truth(self) -> TruthState | None:
        return None if self.sim is None else self.sim.truth()

    def describe(self) -> dict[str, object]:
        out: dict[str, object] = {
            "terrain": self.terrain,
            "seed": self.seed,
            "model": self.model,
            "sessions": self.sessions,
            "watchdog_trips": self.watchdog_trips,
        }
        if self.sim is not None:
            out["t_s"] = self.t_s
        return out
