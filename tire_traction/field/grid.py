"""The map's metric grid: the UTM zone of the run (pyproj), square cells in metres.

The zone is that of the first usable fix of the map's first bag (zone = floor((lon + 180)
/ 6) + 1, north EPSG:326zz or south EPSG:327zz; the Norway / Svalbard exceptions are not
applied: a field there is mapped in its regular 6-degree zone, still square and metric).
Cells are aligned to multiples of the cell size in easting and northing, so every bag of a
field, and every part of a split bag, falls into the same cells.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

__all__ = ["Grid", "utm_epsg"]


def utm_epsg(longitude_deg: float, latitude_deg: float) -> int:
    """The EPSG code of the UTM zone (WGS84) holding a point."""
    zone = int(math.floor((longitude_deg + 180.0) / 6.0)) % 60 + 1
    return (32600 if latitude_deg >= 0 else 32700) + zone


@lru_cache(maxsize=16)
def _transformer(src: int, dst: int):
    """A pyproj Transformer (lon/lat order), built once per pair (building one costs tens of
    milliseconds)."""
    from pyproj import Transformer
    return Transformer.from_crs(src, dst, always_xy=True)


@dataclass(frozen=True)
class Grid:
    """Square cells of ``cell_m`` metres in the UTM zone ``epsg``."""

    epsg: int
    cell_m: float

    @classmethod
    def for_point(cls, longitude_deg: float, latitude_deg: float, cell_m: float) -> "Grid":
        return cls(utm_epsg(longitude_deg, latitude_deg), float(cell_m))

    @property
    def zone(self) -> str:
        """'32N', '19S', ..."""
        return f"{self.epsg % 100}{'N' if self.epsg < 32700 else 'S'}"

    def _fwd(self):
        return _transformer(4326, self.epsg)

    def _inv(self):
        return _transformer(self.epsg, 4326)

    def project(self, longitude_deg, latitude_deg):
        """(easting, northing) [m] of WGS84 points (arrays)."""
        e, n = self._fwd().transform(np.asarray(longitude_deg, dtype=float),
                                     np.asarray(latitude_deg, dtype=float))
        return np.asarray(e, dtype=float), np.asarray(n, dtype=float)

    def cell_of(self, easting_m, northing_m):
        """(column, row) integer indices: the cell [col c, (col + 1) c) x [row c, ...)."""
        c = self.cell_m
        return (np.floor(np.asarray(easting_m) / c).astype(np.int64),
                np.floor(np.asarray(northing_m) / c).astype(np.int64))

    def corners_lonlat(self, col: int, row: int):
        """The cell's exterior ring as [[lon, lat], ...] (5 points, closed, counter-
        clockwise: RFC 7946's right-hand rule), WGS84 degrees."""
        c = self.cell_m
        e = np.array([col, col + 1, col + 1, col, col], dtype=float) * c
        n = np.array([row, row, row + 1, row + 1, row], dtype=float) * c
        lon, lat = self._inv().transform(e, n)
        return [[round(float(a), 9), round(float(b), 9)] for a, b in zip(lon, lat)]

    def to_lonlat(self, easting_m, northing_m):
        lon, lat = self._inv().transform(np.asarray(easting_m, dtype=float),
                                         np.asarray(northing_m, dtype=float))
        return np.asarray(lon, dtype=float), np.asarray(lat, dtype=float)
