"""The ``ssmr sim`` configuration (YAML): which simulated robot, and where its links listen."""

from __future__ import annotations

import ipaddress

from pydantic import Field, field_validator, model_validator

from ssmr_cli.config.loader import StrictModel
from ssmr_cli.sim import DEFAULT_MODEL, MODELS
from ssmr_cli.sim.servers.host import FIELD_ORIGIN
from ssmr_cli.sim.terrain import PRESETS


def parse_host_port(value: str) -> tuple[str, int]:
    """``HOST:PORT`` -> (host, port); ValueError names the expected form."""
    host, sep, port = value.rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 <= int(port) <= 65535:
        raise ValueError(f"{value!r} is not HOST:PORT (e.g. 127.0.0.1:8101; port 0: any free)")
    return host.strip("[]"), int(port)


def is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


class EndpointConfig(StrictModel):
    """Where one device is served: a pseudo-terminal and/or a TCP ``HOST:PORT``."""

    pty: bool = False
    tcp: str | None = None

    @field_validator("tcp")
    @classmethod
    def _tcp(cls, v: str | None) -> str | None:
        if v is not None:
            parse_host_port(v)
        return v

    @model_validator(mode="after")
    def _somewhere(self) -> EndpointConfig:
        if not self.pty and self.tcp is None:
            raise ValueError("serve it somewhere: set pty: true and/or tcp: HOST:PORT")
        return self


class OriginConfig(StrictModel):
    """The field's origin: where the simulated robot starts (WGS-84, height above ellipsoid)."""

    lat_deg: float = Field(FIELD_ORIGIN.lat0_deg, ge=-89.0, le=89.0)
    lon_deg: float = Field(FIELD_ORIGIN.lon0_deg, ge=-180.0, le=180.0)
    height_m: float = Field(FIELD_ORIGIN.h0_m, ge=-500.0, le=9000.0)


class SimConfig(StrictModel):
    terrain: str = "grass"
    seed: int = Field(0, ge=0)
    model: str = DEFAULT_MODEL
    robot_name: str = Field("ssmr-sim", pattern=r"^[A-Za-z0-9_.-]{1,32}$")
    robot: EndpointConfig = EndpointConfig(pty=True, tcp="127.0.0.1:8101")
    imu: EndpointConfig | None = EndpointConfig(pty=True)
    gps: EndpointConfig | None = EndpointConfig(pty=True)
    origin: OriginConfig = OriginConfig()
    #: motors stop this long after the last command (ARCOS CONFIG ``watchdog``)
    watchdog_s: float = Field(2.0, gt=0, le=60)
    #: stop serving when the robot client sends CLOSE (tests, scripted runs)
    exit_on_close: bool = False
    #: bind TCP listeners to non-loopback addresses (otherwise refused)
    allow_remote: bool = False
    #: print session events on stderr
    verbose: bool = True

    @field_validator("terrain")
    @classmethod
    def _terrain(cls, v: str) -> str:
        if v not in PRESETS:
            raise ValueError(f"unknown terrain {v!r}; expected one of {sorted(PRESETS)}")
        return v

    @field_validator("model")
    @classmethod
    def _model(cls, v: str) -> str:
        if v not in MODELS:
            raise ValueError(f"unknown model {v!r}; expected one of {sorted(MODELS)}")
        return v

    @model_validator(mode="after")
    def _loopback(self) -> SimConfig:
        if self.allow_remote:
            return self
        for name in ("robot", "imu", "gps"):
            ep = getattr(self, name)
            if ep is not None and ep.tcp is not None:
                host, _ = parse_host_port(ep.tcp)
                if not is_loopback(host):
                    raise ValueError(
                        f"{name}.tcp: {ep.tcp!r} is not a loopback address; "
                        "set allow_remote: true to serve other machines"
                    )
        return self
