"""Local east-north-up metres around an origin fix (a field of about 100 m).

The formula of the sensors fact sheet §3: with s = sin φ0 on WGS-84
(a = 6378137 m, e² = 0.00669438),

    R_N = a / √(1 − e² s²),   R_M = R_N (1 − e²) / (1 − e² s²),
    E = Δλ (R_N + h0) cos φ0,   N = Δφ (R_M + h0),   U = h − h0,

within 2–4 mm of ``pymap3d.geodetic2enu`` over ±100 m. :meth:`LocalEnu.to_geodetic` is its
exact inverse (the simulator turns its positions into fixes with it). Works on floats and
on numpy arrays alike.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TypeVar

import numpy as np

WGS84_A_M = 6378137.0
WGS84_E2 = 0.00669438

F = TypeVar("F", float, np.ndarray)


@dataclass(frozen=True, slots=True)
class LocalEnu:
    """A local tangent frame at (``lat0_deg``, ``lon0_deg``, ``h0_m``), h above the ellipsoid."""

    lat0_deg: float
    lon0_deg: float
    h0_m: float = 0.0
    _east_m_per_rad: float = field(init=False, repr=False, compare=False)
    _north_m_per_rad: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        phi0 = np.radians(self.lat0_deg)
        w = 1.0 - WGS84_E2 * np.sin(phi0) ** 2
        r_n = WGS84_A_M / np.sqrt(w)
        r_m = r_n * (1.0 - WGS84_E2) / w
        object.__setattr__(self, "_east_m_per_rad", float((r_n + self.h0_m) * np.cos(phi0)))
        object.__setattr__(self, "_north_m_per_rad", float(r_m + self.h0_m))

    def to_enu(self, lat_deg: F, lon_deg: F, h_m: F) -> tuple[F, F, F]:
        """(east, north, up) in metres of a geodetic position (degrees, metres)."""
        d_lon = (lon_deg - self.lon0_deg + 180.0) % 360.0 - 180.0  # across the antimeridian
        east = np.radians(d_lon) * self._east_m_per_rad
        north = np.radians(lat_deg - self.lat0_deg) * self._north_m_per_rad
        return east, north, h_m - self.h0_m

    def to_geodetic(self, east_m: F, north_m: F, up_m: F) -> tuple[F, F, F]:
        """(lat deg, lon deg, h m) of a local position; the inverse of :meth:`to_enu`."""
        lat = self.lat0_deg + np.degrees(north_m / self._north_m_per_rad)
        lon = self.lon0_deg + np.degrees(east_m / self._east_m_per_rad)
        return lat, (lon + 180.0) % 360.0 - 180.0, up_m + self.h0_m
