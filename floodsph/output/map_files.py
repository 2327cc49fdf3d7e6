"""The files of the flood maps: GeoTIFFs (rasterio, in the site CRS) and PNGs with a colour bar and a scale bar in 3D, maxima.csv and its PNG in 2D; every file written atomically and listed in the run manifest."""

from __future__ import annotations

import io
import math
from pathlib import Path

import numpy as np

from floodsph.case.site import MapGrid, SiteFrame, raster_rows
from floodsph.output.atomic import atomic_path, atomic_write_bytes, atomic_write_text, recorded
from floodsph.output.hazard import HAZARD_BOUNDS, HAZARD_CLASSES
from floodsph.output.maps import CSV_NAME, CSV_PNG, HAZARD_CLASS_STEM, MAP_QUANTITIES, MAPS_DIR, MapState

FLOAT_NODATA = -9999.0  #: nodata of the float rasters (cells never wet; arrival: never arrived)
CLASS_NODATA = 0  #: nodata of hazard_class.tif (uint8 classes 1..4)
CLASS_COLOURS = ("#ffe680", "#ffa640", "#f0503c", "#8c1e78")  #: Low, Moderate, Significant, Extreme
#: the colour maps of the PNGs by file stem
COLOUR_MAPS = {"max_depth_m": "Blues", "max_speed_ms": "viridis", "max_depth_velocity_m2s": "magma_r",
               "hazard_rating": "YlOrRd", "arrival_time_s": "plasma"}


def write_maps(run_dir: Path, state: MapState, grid: MapGrid, site: SiteFrame, wet_depth: float, land_use, case: str,
               note: str, manifest=None, log=print, out_dir: Path | None = None, png: bool = True,
               source: str = "run", outlines=()) -> list[str]:
    """Write the maps of ``state`` into ``out_dir`` (default ``run_dir/maps``); returns the paths written,
    relative to ``run_dir`` where they lie inside it. ``note`` says how the maxima were sampled and ``source``
    whether during the run ("run") or from its frames ("frames"); both go into the GeoTIFF tags
    (``floodsph_sampling``, ``floodsph_source``) and the CSV comment; ``outlines``: the buildings' rings in site
    coordinates [m], drawn on the PNGs. A PNG that fails is a warning through ``log``, never an error."""
    run_dir = Path(run_dir)
    out_dir = Path(out_dir) if out_dir is not None else run_dir / MAPS_DIR
    values = state.maps(wet_depth)
    tags = {"floodsph_case": case, "floodsph_source": source, "floodsph_sampling": note,
            "floodsph_wet_depth_m": f"{wet_depth:g}", "floodsph_debris_factor": str(land_use),
            "floodsph_frame": site.describe()}
    written: list[Path] = []
    if grid.dim == 1:
        csv, fig = out_dir / Path(CSV_NAME).name, out_dir / Path(CSV_PNG).name
        with recorded(manifest, csv):
            atomic_write_text(csv, maxima_csv_text(values, grid, note, tags))
        written.append(csv)
        if png:
            _try(log, written, manifest, fig, lambda: plot_maxima_2d(fig, values, grid, case, note))
        return [_rel(p, run_dir) for p in written]
    for stem, label, unit, _ in MAP_QUANTITIES:
        tif = out_dir / f"{stem}.tif"
        with recorded(manifest, tif):
            write_geotiff(tif, values[stem], grid, site, np.float32, FLOAT_NODATA,
                          {**tags, "floodsph_quantity": label, "floodsph_unit": unit}, f"{label} [{unit}]")
        written.append(tif)
        if png:
            fig = out_dir / f"{stem}.png"
            _try(log, written, manifest, fig, lambda fig=fig, stem=stem, label=label, unit=unit: plot_map(
                fig, values[stem], grid, site, f"{label} [{unit}]", f"{case}: {label}", note, COLOUR_MAPS[stem],
                outlines=outlines))
    tif = out_dir / f"{HAZARD_CLASS_STEM}.tif"
    classes = "; ".join(f"{c} {name} ({words})" for c, name, words in HAZARD_CLASSES)
    with recorded(manifest, tif):
        write_geotiff(tif, values[HAZARD_CLASS_STEM], grid, site, np.uint8, CLASS_NODATA,
                      {**tags, "floodsph_quantity": "hazard class of the maximum HR", "floodsph_classes": classes},
                      "hazard class (1 Low, 2 Moderate, 3 Significant, 4 Extreme)")
    written.append(tif)
    if png:
        fig = out_dir / f"{HAZARD_CLASS_STEM}.png"
        _try(log, written, manifest, fig, lambda: plot_map(fig, values[HAZARD_CLASS_STEM], grid, site, "hazard class",
                                                           f"{case}: hazard to people (FD2320)", note, None,
                                                           classes=True, outlines=outlines))
    return [_rel(p, run_dir) for p in written]


def _rel(path: Path, root: Path) -> str:
    try:
        return path.resolve().relative_to(root.resolve()).as_posix()
    except ValueError:
        return str(path)


def _try(log, written: list, manifest, path: Path, draw) -> None:
    """Draw a figure; a failure is logged (a picture must not cost the maps)."""
    try:
        with recorded(manifest, path):
            draw()
        written.append(path)
    except Exception as exc:  # matplotlib can fail in many ways; the rasters are what matters
        log(f"  warning: could not draw {path.name}: {exc}")


def write_geotiff(path: Path, values: np.ndarray, grid: MapGrid, site: SiteFrame, dtype, nodata, tags: dict,
                  description: str) -> None:
    """One-band GeoTIFF of a grid array ``values`` (nx, ny), NaN → ``nodata``: the site CRS (none without
    [site]), the affine transform of :meth:`SiteFrame.raster_transform`, deflate-compressed, with ``tags``."""
    import rasterio
    from rasterio.crs import CRS

    data = raster_rows(values.reshape(grid.shape))
    if np.issubdtype(dtype, np.floating):
        data = np.where(np.isnan(data), nodata, data).astype(dtype)
    else:
        data = data.astype(dtype)
    crs = CRS.from_wkt(site.crs.to_wkt()) if site.crs is not None else None
    with rasterio.Env(GDAL_PAM_ENABLED="NO"), atomic_path(path) as tmp:
        with rasterio.open(tmp, "w", driver="GTiff", width=data.shape[1], height=data.shape[0], count=1,
                           dtype=np.dtype(dtype).name, crs=crs, transform=site.raster_transform(grid), nodata=nodata,
                           compress="deflate") as ds:
            ds.write(data, 1)
            ds.update_tags(**tags)
            ds.set_band_description(1, description)


def nice_length(span: float) -> float:
    """A round length (1, 2 or 5 × 10^k) [m] near a fifth of ``span`` [m]: the scale bar's."""
    target = max(span, 1e-12) / 5.0
    k = math.floor(math.log10(target))
    return min((m * 10.0**k for m in (1, 2, 5, 10)), key=lambda v: abs(v - target))


def draw_scale_bar(ax, extent) -> None:
    """A black bar of :func:`nice_length` [m] in the lower-left corner of the map, labelled."""
    west, east, south, north = extent
    length = nice_length(east - west)
    x0, y0 = west + 0.05 * (east - west), south + 0.06 * (north - south)
    ax.plot([x0, x0 + length], [y0, y0], color="k", lw=3, solid_capstyle="butt")
    ax.text(x0 + 0.5 * length, y0 + 0.02 * (north - south), f"{length:g} m", ha="center", va="bottom", fontsize=8)


def draw_outlines(ax, outlines) -> None:
    """Building outlines (rings of (x, y) vertices in site coordinates [m]), drawn over the map."""
    for ring in outlines or ():
        xy = np.asarray(ring, float)
        ax.plot(xy[:, 0], xy[:, 1], color="k", lw=0.6)


def plot_map(path: Path, values: np.ndarray, grid: MapGrid, site: SiteFrame, label: str, title: str, note: str, cmap,
             classes: bool = False, outlines=None) -> None:
    """PNG of one map in site coordinates: the raster (cells never wet left white), a colour bar (the four
    hazard classes with ``classes``), a scale bar, ``outlines`` (:func:`draw_outlines`)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.colors import BoundaryNorm, ListedColormap
    from matplotlib.figure import Figure

    west, north = site.raster_corner(grid)
    east, south = west + grid.shape[0] * grid.cell, north - grid.shape[1] * grid.cell
    extent = (west, east, south, north)
    data = raster_rows(values.reshape(grid.shape)).astype(float)
    aspect = (north - south) / max(east - west, 1e-12)
    fig = Figure(figsize=(7.5, min(9.0, max(3.0, 6.0 * aspect + 0.6))), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    if classes:
        data = np.where(data == 0, np.nan, data)
        cm = ListedColormap(CLASS_COLOURS)
        image = ax.imshow(data, extent=extent, origin="upper", cmap=cm, norm=BoundaryNorm([0.5, 1.5, 2.5, 3.5, 4.5], 4),
                          interpolation="nearest")
        bar = fig.colorbar(image, ax=ax, ticks=[1, 2, 3, 4], shrink=0.85)
        bar.ax.set_yticklabels([f"{name}\n({words})" for _, name, words in HAZARD_CLASSES], fontsize=7)
        bar.set_label(f"{label} (HR bounds {', '.join(f'{b:g}' for b in HAZARD_BOUNDS)})")
    else:
        image = ax.imshow(data, extent=extent, origin="upper", cmap=cmap, interpolation="nearest")
        fig.colorbar(image, ax=ax, shrink=0.85).set_label(label)
    draw_outlines(ax, outlines)
    draw_scale_bar(ax, extent)
    geo = site.crs is not None
    ax.set_xlabel("easting E [m]" if geo else "x [m] (case frame)")
    ax.set_ylabel("northing N [m]" if geo else "y [m] (case frame)")
    ax.set_xlim(west, east)
    ax.set_ylim(south, north)
    ax.set_aspect("equal")
    ax.ticklabel_format(useOffset=False, style="plain")
    ax.set_title(title, fontsize=10)
    ax.tick_params(axis="x", labelrotation=30)
    fig.supxlabel(f"{site.describe()}\n{note}", fontsize=7)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight", pad_inches=0.15)
    atomic_write_bytes(path, buf.getvalue())


def maxima_csv_text(values: dict, grid: MapGrid, note: str, tags: dict) -> str:
    """maxima.csv (2D): comment lines, then ``x_m`` and one column per quantity, one row per station."""
    cols = [q[0] for q in MAP_QUANTITIES]
    lines = [f"# floodsph flood maxima along x, case {tags['floodsph_case']}: {note}; wet_depth "
             f"{tags['floodsph_wet_depth_m']} m, debris factor {tags['floodsph_debris_factor']}; nan: never wet "
             "(arrival: never arrived); hazard_class 1 Low, 2 Moderate, 3 Significant, 4 Extreme, 0 never wet",
             "x_m," + ",".join(cols) + f",{HAZARD_CLASS_STEM}"]
    x = grid.axis_centres(0)
    for i, xi in enumerate(x):
        row = [f"{xi:.9g}"] + [("nan" if np.isnan(values[c][i]) else f"{values[c][i]:.9g}") for c in cols]
        lines.append(",".join(row + [str(int(values[HAZARD_CLASS_STEM][i]))]))
    return "\n".join(lines) + "\n"


def read_maxima_csv(path: Path) -> dict[str, np.ndarray]:
    """{column: array} of a maxima.csv written by :func:`maxima_csv_text`."""
    body = [ln for ln in Path(path).read_text(encoding="utf-8").splitlines() if ln and not ln.startswith("#")]
    names = body[0].split(",")
    data = np.array([[float(v) for v in ln.split(",")] for ln in body[1:]]).reshape(-1, len(names))
    return {n: data[:, k] for k, n in enumerate(names)}


def plot_maxima_2d(path: Path, values: dict, grid: MapGrid, case: str, note: str) -> None:
    """PNG of the 2D maxima against x: depth, speed, HR (with the class bounds) and arrival time."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    x = grid.axis_centres(0)
    fig = Figure(figsize=(7.5, 8.0))
    FigureCanvasAgg(fig)
    axes = fig.subplots(4, 1, sharex=True)
    for ax, stem in zip(axes, ("max_depth_m", "max_speed_ms", "hazard_rating", "arrival_time_s")):
        label, unit = next((q[1], q[2]) for q in MAP_QUANTITIES if q[0] == stem)
        ax.plot(x, values[stem], "-", lw=1.2)
        ax.set_ylabel(f"{stem}\n[{unit}]", fontsize=8)
        ax.grid(alpha=0.3)
        if stem == "hazard_rating":
            for b in HAZARD_BOUNDS:
                ax.axhline(b, color="0.5", lw=0.6, ls="--")
    axes[-1].set_xlabel("x [m]")
    axes[0].set_title(f"{case}: flood maxima along x", fontsize=10)
    fig.text(0.01, 0.005, note, fontsize=6, va="bottom")
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100, bbox_inches="tight", pad_inches=0.15)
    atomic_write_bytes(path, buf.getvalue())
