"""WGS84 <-> ``map`` conversion: the one place in the stack that converts.

The map frame is East-North-Up at a datum on the WGS84 ellipsoid, height 0 m for the datum and
every point, up dropped (the scenario format's definition). Computed with pymap3d.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pymap3d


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

    def __post_init__(self) -> None:
        if not (np.isfinite(self.datum_lat) and np.isfinite(self.datum_lon)):
            raise ValueError(f"datum must be finite, got ({self.datum_lat}, {self.datum_lon})")
        if not (-90.0 <= self.datum_lat <= 90.0 and -180.0 <= self.datum_lon <= 180.0):
            raise ValueError(f"datum out of range: lat {self.datum_lat}, lon {self.datum_lon}")

    def to_map(self, lat, lon):
        """Geodetic (deg) -> map (x east, y north; m). Scalars or arrays."""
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
        x_a = np.asarray(x, dtype=float)
        lat, lon, _ = pymap3d.enu2geodetic(
            x_a, np.asarray(y, dtype=float), np.zeros_like(x_a), self.datum_lat, self.datum_lon, 0.0
        )
        return lat, lon
