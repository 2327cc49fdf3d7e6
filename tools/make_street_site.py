"""Writes the data files of the built-in case street-site: its terrain (GeoTIFF) and building footprints (GeoJSON).

The street is synthetic but laid out as a UK residential street is (Manual for Streets; DMRB CD 526 for the
camber): a 4 m carriageway falling 1 % along its length (east), cambered 2 % from its crown to the gutters, with
0.10 m kerbs up to 1.5 m pavements that fall 2 % toward the road, and terraced building fronts along both sides,
the southern row broken by a 2 m alley behind a dropped kerb, falling 2 % away from the road. British National Grid (EPSG:27700); the case frame's origin is at
E 530000, N 180000, Z 10 m.

    python tools/make_street_site.py floodsph/cases/street-site

Rerunning it rewrites the two files byte for byte (no timestamps).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

CRS = "EPSG:27700"
ORIGIN = (530000.0, 180000.0, 10.0)  #: E, N, Z [m] of the case frame's (0, 0, 0)
LENGTH, WIDTH = 20.0, 10.0  #: the street's extent along x (east) and y (north) [m]
CELL = 0.1  #: DEM cell [m]
MARGIN = 1.0  #: DEM beyond the case's street on every side [m] (the case takes a window)
SLOPE = 0.01  #: longitudinal fall toward +x
CAMBER = 0.02  #: carriageway cross-fall from the crown to each gutter
KERB = 0.10  #: kerb upstand [m]
PAVEMENT_FALL = 0.02  #: pavement cross-fall toward the kerb
CARRIAGEWAY = (3.0, 7.0)  #: y of the two kerb lines [m]
CROWN_Z = 0.30  #: crown height at x = 0 above the origin [m]


ALLEY = (11.0, 13.0)  #: x of the alley's two sides [m], between the southern buildings S2 and S3
ALLEY_FALL = 0.02  #: the alley falls away from the road, over a dropped kerb (a vehicle crossover)


def elevation(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Ground height above the origin's Z [m] at case-frame points (x, y) [m]."""
    lo, hi = CARRIAGEWAY
    crown_y = 0.5 * (lo + hi)
    z_crown = CROWN_Z - SLOPE * x
    z_gutter = z_crown - CAMBER * (0.5 * (hi - lo))
    z = z_crown - CAMBER * np.abs(y - crown_y)
    behind = np.where(y < lo, lo - y, np.where(y > hi, y - hi, 0.0))
    z = np.where(behind > 0.0, z_gutter + KERB + PAVEMENT_FALL * behind, z)
    alley = (x > ALLEY[0]) & (x < ALLEY[1]) & (y < lo)  # the kerb dropped to the gutter, falling away south
    return np.where(alley, z_gutter - ALLEY_FALL * (lo - y), z)


#: building fronts (x0, x1, y0, y1) [m], case frame, with their heights above the ground [m] and ids
BUILDINGS = [
    ("S1", (0.0, 6.0, 0.0, 1.5), 1.0), ("S2", (6.0, 11.0, 0.0, 1.5), 1.0), ("S3", (13.0, 20.0, 0.0, 1.5), 1.0),
    ("N1", (0.0, 7.0, 8.5, 10.0), 1.0), ("N2", (7.0, 14.0, 8.5, 10.0), 1.0), ("N3", (14.0, 20.0, 8.5, 10.0), 1.0),
]


def write_terrain(path: Path) -> None:
    import rasterio
    from rasterio.transform import from_origin

    nx = int(round((LENGTH + 2 * MARGIN) / CELL))
    ny = int(round((WIDTH + 2 * MARGIN) / CELL))
    x = -MARGIN + (np.arange(nx) + 0.5) * CELL
    y = WIDTH + MARGIN - (np.arange(ny) + 0.5) * CELL  # row 0 is the north edge
    gx, gy = np.meshgrid(x, y)
    z = (ORIGIN[2] + elevation(gx, gy)).astype(np.float32)
    transform = from_origin(ORIGIN[0] - MARGIN, ORIGIN[1] + WIDTH + MARGIN, CELL, CELL)
    with rasterio.open(path, "w", driver="GTiff", width=nx, height=ny, count=1, dtype="float32", crs=CRS,
                       transform=transform, nodata=-9999.0) as ds:
        ds.write(z, 1)
        ds.update_tags(source="floodsph tools/make_street_site.py: synthetic street, 1 % fall, 2 % camber, "
                              "0.1 m kerbs", units="m above datum")


def write_buildings(path: Path) -> None:
    e0, n0 = ORIGIN[0], ORIGIN[1]
    features = []
    for ident, (x0, x1, y0, y1), height in BUILDINGS:
        ring = [[e0 + x0, n0 + y0], [e0 + x1, n0 + y0], [e0 + x1, n0 + y1], [e0 + x0, n0 + y1], [e0 + x0, n0 + y0]]
        features.append({"type": "Feature", "properties": {"id": ident, "height_m": height},
                         "geometry": {"type": "Polygon", "coordinates": [ring]}})
    data = {"type": "FeatureCollection", "name": "street-site buildings",
            "crs": {"type": "name", "properties": {"name": "urn:ogc:def:crs:EPSG::27700"}}, "features": features}
    path.write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")


def main(folder: str) -> None:
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    write_terrain(out / "terrain.tif")
    write_buildings(out / "buildings.geojson")
    print(f"wrote {out / 'terrain.tif'} and {out / 'buildings.geojson'}")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "floodsph/cases/street-site")
