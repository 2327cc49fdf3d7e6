"""Reading a DEM (a GeoTIFF, an ESRI ASCII grid, any raster rasterio reads) into an elevation grid on cell
centres in the case frame, and the bilinear surface through it.

A raster is read through rasterio: the part a window needs, reprojected to the site CRS when it has another
(rasterio.vrt.WarpedVRT, bilinear resampling), its nodata cells marked NaN, its coordinates shifted into the
case frame by the site origin (case/site.py, SiteFrame): x = E − E0, y = N − N0, z = elevation − Z0 [m].
Without a [site] the raster's coordinates are the case frame's as they are (its CRS, if any, is not used);
a raster without a CRS under a georeferenced [site] is taken to be in the site CRS. Reading errors are
CaseConfigErrors naming ``field`` (the entry's field that names the file) and the file.
"""

from __future__ import annotations

import functools
import os
from dataclasses import dataclass

import numpy as np

from floodsph.case.site import SiteFrame
from floodsph.config.errors import CaseConfigError

#: how many nodata cells an error lists by position
NODATA_SHOWN = 3


@dataclass(frozen=True)
class ElevationGrid:
    """Elevations ``z[i, j]`` [m] at the cell centres (``x[i]``, ``y[j]``) [m] of a raster, case frame, x and y
    ascending (at least two of each), NaN on a nodata cell; the surface is their bilinear interpolation over
    ``lower``–``upper`` [m] (x, y): the window's part of the cell-centre hull."""

    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    lower: tuple[float, float]
    upper: tuple[float, float]

    def _cells(self, xy: np.ndarray):
        """(i, j, u, v, inside) of horizontal points: the bilinear patch [x_i, x_i+1] × [y_j, y_j+1] each lies in,
        their local coordinates u, v in [0, 1] in it, and whether they lie over the surface's extent."""
        xy = np.asarray(xy, float).reshape(-1, 2)
        inside = np.all((xy >= np.asarray(self.lower)) & (xy <= np.asarray(self.upper)), axis=1)
        i = np.clip(np.searchsorted(self.x, xy[:, 0], side="right") - 1, 0, len(self.x) - 2)
        j = np.clip(np.searchsorted(self.y, xy[:, 1], side="right") - 1, 0, len(self.y) - 2)
        u = (xy[:, 0] - self.x[i]) / (self.x[i + 1] - self.x[i])
        v = (xy[:, 1] - self.y[j]) / (self.y[j + 1] - self.y[j])
        return i, j, u, v, inside

    def height(self, xy: np.ndarray) -> np.ndarray:
        """Surface z [m] over horizontal points ``xy`` (n, 2) [m], NaN outside the extent: the bilinear
        interpolation z = (1−u)(1−v) z00 + u(1−v) z10 + (1−u)v z01 + uv z11 of the patch's four corners."""
        i, j, u, v, inside = self._cells(xy)
        z = self.z
        out = ((1 - u) * (1 - v) * z[i, j] + u * (1 - v) * z[i + 1, j] + (1 - u) * v * z[i, j + 1]
               + u * v * z[i + 1, j + 1])
        return np.where(inside, out, np.nan)


def _problem(field: str, message: str) -> CaseConfigError:
    return CaseConfigError([(field, message)])


def _site_crs_of(raster_crs, site: SiteFrame, file: str, field: str):
    """The pyproj CRS the raster must be reprojected to, or None when it is already in the site's frame
    (no [site], no raster CRS, or the same CRS); a CaseConfigError when no transformation exists."""
    from pyproj import CRS, Transformer
    from pyproj.exceptions import CRSError, ProjError

    if not site.georeferenced or raster_crs is None:
        return None
    try:
        own = CRS.from_user_input(raster_crs.to_wkt())
    except CRSError as exc:
        raise _problem(field, f"{file!r}: its CRS is not one pyproj reads ({exc})") from None
    if own.equals(site.crs, ignore_axis_order=True):
        return None
    try:  # no coordinate operation between them (an engineering CRS, say): refused here, not in GDAL's warper
        Transformer.from_crs(own, site.crs, always_xy=True)
    except ProjError as exc:
        raise _problem(field, f"{file!r} is in {own.name}, which cannot be reprojected to the site CRS "
                       f"{site.crs.name} ({exc})") from None
    return site.crs


def _open_warped(src, target, file: str, field: str):
    """``src`` as seen in the CRS ``target`` (rasterio WarpedVRT, bilinear resampling, nodata NaN), or ``src``
    itself when ``target`` is None."""
    import rasterio.errors
    from rasterio.enums import Resampling
    from rasterio.vrt import WarpedVRT

    if target is None:
        return src
    try:
        return WarpedVRT(src, crs=target.to_wkt(), resampling=Resampling.bilinear, nodata=np.nan, dtype="float64")
    except (rasterio.errors.RasterioError, RuntimeError, ValueError) as exc:  # GDAL's CPLE_* errors included
        raise _problem(field, f"{file!r} cannot be reprojected from {src.crs} to the site CRS {target.name} "
                       f"({exc})") from None


def _centre_span(centres: np.ndarray, lo: float, hi: float) -> tuple[int, int]:
    """(first, stop) indices into ascending cell centres [m] of the cells whose bilinear patches cover [lo, hi]
    [m]: the last centre at or below lo to the first at or above hi (the raster's ends where it is shorter)."""
    first = min(max(int(np.searchsorted(centres, lo, side="right")) - 1, 0), len(centres) - 2)
    last = min(int(np.searchsorted(centres, hi, side="left")), len(centres) - 1)
    return first, max(last + 1, first + 2)


def _read(file: str, window: tuple[float, float, float, float] | None, site: SiteFrame,
          field: str) -> ElevationGrid:
    """The elevation grid of ``file`` over ``window`` ([E_min, N_min, E_max, N_max] in the site CRS; None: the
    whole raster), see the module docstring; nodata cells NaN."""
    import rasterio
    import rasterio.errors
    from rasterio.windows import Window

    try:
        src = rasterio.open(file)
    except rasterio.errors.RasterioIOError as exc:
        raise _problem(field, f"{file!r} is not a raster rasterio reads ({exc})") from None
    with src:
        ds = _open_warped(src, _site_crs_of(src.crs, site, file, field), file, field)
        try:
            t = ds.transform
            if t.b != 0.0 or t.d != 0.0:
                raise _problem(field, f"{file!r} has a rotated grid (transform {tuple(t)[:6]}); warp it north-up")
            east = t.c + (np.arange(ds.width) + 0.5) * t.a  # cell centres, in the raster's order
            north = t.f + (np.arange(ds.height) + 0.5) * t.e
            ex, nx = np.sort(east), np.sort(north)
            if len(ex) < 2 or len(nx) < 2:
                raise _problem(field, f"{file!r} has {ds.width} × {ds.height} cells: the bilinear surface needs "
                               "at least 2 × 2")
            lo, hi = (ex[0], nx[0]), (ex[-1], nx[-1])
            if window is not None:
                w = window
                lo, hi = (max(w[0], ex[0]), max(w[1], nx[0])), (min(w[2], ex[-1]), min(w[3], nx[-1]))
                # a window of positive width must overlap with positive width (a transect's may be a line)
                if not all(lo[k] < hi[k] or (w[k] == w[k + 2] and lo[k] == hi[k]) for k in (0, 1)):
                    raise _problem("window", f"[{', '.join(f'{c:g}' for c in w)}] does not overlap the raster "
                                   f"{file!r}, whose cell centres span E {ex[0]:g}–{ex[-1]:g}, N {nx[0]:g}–"
                                   f"{nx[-1]:g} m in the site CRS")
            c0, c1 = _centre_span(ex, lo[0], hi[0])
            r0, r1 = _centre_span(nx, lo[1], hi[1])
            # ascending-coordinate index ranges → the raster's columns and rows
            cols = np.sort(np.argsort(east)[c0:c1])
            rows = np.sort(np.argsort(north)[r0:r1])
            band = ds.read(1, window=Window(int(cols[0]), int(rows[0]), len(cols), len(rows)), masked=True)
        finally:
            if ds is not src:
                ds.close()
    elev = np.ma.filled(band.astype(np.float64), np.nan)  # (rows, cols), the raster's order
    elev = np.where(np.isfinite(elev), elev, np.nan).T  # [column (E), row (N)]
    e_sel, n_sel = east[cols], north[rows]
    ix, iy = np.argsort(e_sel), np.argsort(n_sel)
    shift = site.to_case(np.zeros(3))  # (−E0, −N0, −Z0): the case frame is the site's shifted by its origin
    grid = ElevationGrid(x=e_sel[ix] + shift[0], y=n_sel[iy] + shift[1], z=elev[np.ix_(ix, iy)] + shift[2],
                         lower=(lo[0] + shift[0], lo[1] + shift[1]), upper=(hi[0] + shift[0], hi[1] + shift[1]))
    for a in (grid.x, grid.y, grid.z):
        a.setflags(write=False)
    return grid


@functools.lru_cache(maxsize=16)
def _cached(file: str, stamp: tuple[int, int], window, crs: str | None, origin: tuple[float, ...],
            field: str) -> ElevationGrid:
    return _read(file, window, SiteFrame(crs, origin), field)


def elevation_grid(file: str, window=None, site_crs: str | None = None, site_origin=(0.0, 0.0, 0.0),
                   field: str = "file") -> ElevationGrid:
    """The :class:`ElevationGrid` of the raster ``file`` over ``window`` ([E_min, N_min, E_max, N_max] [m] in the
    site CRS, None: the whole raster), for the site ``site_crs`` (a pyproj string; None: no [site]) with the
    case origin ``site_origin`` (E, N[, Z]) [m]; read once per (file and its modification, window, site) —
    shapes are made per call, the grid is shared (read-only arrays). ``field``: the entry's field naming the
    file, for the errors."""
    try:
        st = os.stat(file)
    except OSError as exc:
        raise _problem(field, f"data file {file!r} cannot be read ({exc.strerror})") from None
    win = None if window is None else tuple(float(c) for c in window)
    return _cached(str(file), (st.st_mtime_ns, st.st_size), win, site_crs,
                   tuple(float(c) for c in site_origin), field)


def nodata_problem(grid: ElevationGrid, site: SiteFrame, file: str, field: str = "file") -> CaseConfigError | None:
    """The error for nodata cells in ``grid`` (every cell of it is one the bilinear surface over its extent
    needs): how many, their span and the first few positions in the site CRS; None if there are none."""
    bad = np.argwhere(np.isnan(grid.z))
    if len(bad) == 0:
        return None
    en = site.to_site(np.column_stack([grid.x[bad[:, 0]], grid.y[bad[:, 1]]]))
    shown = ", ".join(f"({e:.6g}, {n:.6g})" for e, n in en[:NODATA_SHOWN])
    return _problem(field, f"{file!r} has {len(bad)} nodata cell(s) where the surface needs elevations (cell "
                    f"centres E {en[:, 0].min():g}–{en[:, 0].max():g}, N {en[:, 1].min():g}–{en[:, 1].max():g} m "
                    f"in the site CRS, e.g. at {shown}{', …' if len(bad) > NODATA_SHOWN else ''}); fill them or "
                    "choose a window without them")
