"""WGS84 <-> ``map`` conversion: the one place in the stack that converts.

The map frame is East-North-Up at a datum on the WGS84 ellipsoid, height 0 m for the datum and
every point, up dropped (the scenario format's definition). Computed with pymap3d; one point
in plain floats here, both ways: map to WGS84 (the simulated GPS, ten fixes per simulated
second: pymap3d's ECEF -> geodetic takes ~0.35 ms a call on a scalar; this ~10 us, equal to
1e-11 deg) and WGS84 to map (the EKF's fixes: equal to pymap3d's within 1e-6 m).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pymap3d

#: WGS84: semi-major axis (m), flattening, first eccentricity squared.
WGS84_A = 6378137.0
WGS84_F = 1.0 / 298.257223563
WGS84_E2 = WGS84_F * (2.0 - WGS84_F)


@dataclass(frozen=True)
class LocalFrame:
    """A local ENU plane at ``(datum_lat, datum_lon)`` (degrees, WGS84).

    >>> frame = LocalFrame(45.0, 7.0)
    >>> x, y = frame.to_map(45.0, 7.0)
    >>> abs(float(x)) < 1e-9 and abs(float(y)) < 1e-9
    True
    >>> lat, lon = frame.to_geodetic(100.0, -50.0)
    >>> [round(float(v), 3) for v in frame.to_map(lat, lon)]
    [100.0, -50.0]
    """

    datum_lat: float
    datum_lon: float
    #: The datum's ECEF position (m) and the ENU axes' sines and cosines (for ``_point``).
    _enu: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not (np.isfinite(self.datum_lat) and np.isfinite(self.datum_lon)):
            raise ValueError(f"datum must be finite, got ({self.datum_lat}, {self.datum_lon})")
        if not (-90.0 <= self.datum_lat <= 90.0 and -180.0 <= self.datum_lon <= 180.0):
            raise ValueError(f"datum out of range: lat {self.datum_lat}, lon {self.datum_lon}")
        phi, lam = math.radians(self.datum_lat), math.radians(self.datum_lon)
        sp, cp, sl, cl = math.sin(phi), math.cos(phi), math.sin(lam), math.cos(lam)
        n = WGS84_A / math.sqrt(1.0 - WGS84_E2 * sp * sp)
        origin = (n * cp * cl, n * cp * sl, n * (1.0 - WGS84_E2) * sp)
        object.__setattr__(self, "_enu", (origin, sp, cp, sl, cl))

    def to_map(self, lat, lon):
        """Geodetic (deg) -> map (x east, y north; m). Scalars (plain floats back) or arrays."""
        if np.ndim(lat) == 0 and np.ndim(lon) == 0:
            return self._map_point(float(lat), float(lon))
        lat_a = np.asarray(lat, dtype=float)
        lon_a = np.asarray(lon, dtype=float)
        x, y, _ = pymap3d.geodetic2enu(
            lat_a, lon_a, np.zeros_like(lat_a), self.datum_lat, self.datum_lon, 0.0
        )
        return x, y

    def to_geodetic(self, x, y):
        """Map (m) -> geodetic (lat, lon; deg) on the plane z = 0 of the ENU frame.

        The plane is tangent at the datum, so the point lies slightly above the ellipsoid away
        from the datum (1 km: 8 cm); the height is dropped, and ``to_map`` of the result gives
        back (x, y) to within 2e-5 m at 1 km (the ellipsoid normal's tilt times that height).
        """
        if np.ndim(x) == 0 and np.ndim(y) == 0:
            return self._point(float(x), float(y))
        x_a = np.asarray(x, dtype=float)
        lat, lon, _ = pymap3d.enu2geodetic(
            x_a, np.asarray(y, dtype=float), np.zeros_like(x_a), self.datum_lat, self.datum_lon, 0.0
        )
        return lat, lon

    def _map_point(self, lat: float, lon: float) -> tuple[float, float]:
        """``to_map`` of one point (deg -> m): geodetic -> ECEF at height 0, then into ENU."""
        (x0, y0, z0), sp, cp, sl, cl = self._enu
        phi, lam = math.radians(lat), math.radians(lon)
        s = math.sin(phi)
        n = WGS84_A / math.sqrt(1.0 - WGS84_E2 * s * s)
        c = math.cos(phi)
        dx, dy = n * c * math.cos(lam) - x0, n * c * math.sin(lam) - y0
        dz = n * (1.0 - WGS84_E2) * s - z0
        east = -sl * dx + cl * dy
        north = -sp * cl * dx - sp * sl * dy + cp * dz
        return east, north

    def _point(self, east: float, north: float) -> tuple[float, float]:
        """``to_geodetic`` of one point (m -> deg): ENU -> ECEF, then ECEF -> geodetic by
        Bowring's start and three fixed-point steps (converged to 1e-11 deg near the surface)."""
        (x0, y0, z0), sp, cp, sl, cl = self._enu
        x = x0 - sl * east - sp * cl * north
        y = y0 + cl * east - sp * sl * north
        z = z0 + cp * north
        p = math.hypot(x, y)
        b = WGS84_A * (1.0 - WGS84_F)
        ep2 = WGS84_E2 / (1.0 - WGS84_E2)
        theta = math.atan2(z * WGS84_A, p * b)
        lat = math.atan2(
            z + ep2 * b * math.sin(theta) ** 3, p - WGS84_E2 * WGS84_A * math.cos(theta) ** 3
        )
        for _ in range(3):
            s = math.sin(lat)
            n = WGS84_A / math.sqrt(1.0 - WGS84_E2 * s * s)
            h = p / math.cos(lat) - n if abs(lat) < 1.5 else z / s - n * (1.0 - WGS84_E2)
            lat = math.atan2(z, p * (1.0 - WGS84_E2 * n / (n + h)))
        return math.degrees(lat), math.degrees(math.atan2(y, x))
