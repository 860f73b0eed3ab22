"""Local ENU around a first fix, against pymap3d.geodetic2enu."""

from __future__ import annotations

import numpy as np
import pymap3d
import pytest

from ssmr_cli.links.ubx.geodesy import LocalEnu


# sensors.md §3 (✅ against pymap3d over ±100 m): max error 1.9 mm at 47°, 3.8 mm at 65°
@pytest.mark.parametrize(("lat0", "tolerance_m"), [(47.0, 2.0e-3), (65.0, 4.0e-3)])
def test_formula_matches_pymap3d_over_a_100_m_field(lat0: float, tolerance_m: float) -> None:
    origin = LocalEnu(lat0, 8.54, 500.0)
    rng = np.random.default_rng(7)
    east, north = rng.uniform(-100.0, 100.0, (2, 400))
    up = rng.uniform(-2.0, 2.0, 400)
    lat, lon, h = pymap3d.enu2geodetic(east, north, up, lat0, 8.54, 500.0)
    ours = np.array(origin.to_enu(lat, lon, h))
    theirs = np.array(pymap3d.geodetic2enu(lat, lon, h, lat0, 8.54, 500.0))
    horizontal = np.hypot(*(ours[:2] - theirs[:2]))
    assert horizontal.max() <= tolerance_m
    # U = h - h0 ignores the Earth's curvature: (100 √2 m)² / 2R ≈ 1.6 mm at the corners
    np.testing.assert_allclose(ours[2], theirs[2], rtol=0, atol=2.0e-3)


def test_to_geodetic_inverts_to_enu() -> None:
    origin = LocalEnu(-33.9, 151.2, 20.0)
    lat, lon, h = origin.to_geodetic(np.array([12.5, -80.0]), np.array([-3.25, 99.0]), 1.0)
    east, north, up = origin.to_enu(lat, lon, h)
    np.testing.assert_allclose(east, [12.5, -80.0], rtol=0, atol=1e-8)
    np.testing.assert_allclose(north, [-3.25, 99.0], rtol=0, atol=1e-8)
    np.testing.assert_allclose(up, 1.0, rtol=0, atol=1e-12)


def test_longitude_difference_wraps_at_the_antimeridian() -> None:
    origin = LocalEnu(0.0, 179.9999)
    east, _, _ = origin.to_enu(0.0, -179.9999, 0.0)
    np.testing.assert_allclose(east, 2e-4 * np.pi / 180 * 6378137.0, rtol=1e-9)
    _, lon, _ = origin.to_geodetic(east, 0.0, 0.0)
    np.testing.assert_allclose(lon, -179.9999, rtol=0, atol=1e-9)
