"""rebuild_maps / `floodsph maps`: the flood maps of a finished run rebuilt from its frames (coarser in time than maps sampled during the run)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from floodsph.case.site import MapGrid, SiteFrame
from floodsph.config.mapping import Maps
from floodsph.output.map_files import write_maps
from floodsph.output.maps import (
    MAPS_DIR,
    STATE_NAME,
    MapState,
    building_summaries,
    map_file_names,
    sample_columns,
    site_rings,
    summary_of,
    water_sampler,
)
from floodsph.output.reader import read_frame, read_run_config, scan_frames
from floodsph.output.run_folder import RunFolderError, RunManifest


def _targets(run_dir: Path, out_dir: Path, names: list[str], manifest, default_out: bool) -> None:
    """RunFolderError unless every map file may be written: never over the maps the run sampled itself
    (without --out), never over a file floodsph did not write (or that was changed since)."""
    if default_out and manifest is not None and STATE_NAME in manifest.files:
        raise RunFolderError(f"{out_dir} holds the maps sampled during the run (every maps.interval, finer in time "
                             "than its frames): give --out DIR to write the maps rebuilt from the frames elsewhere")
    blocked = []
    for name in names:
        p = out_dir / name
        if not (p.exists() or p.is_symlink()):
            continue
        try:
            rel = p.resolve().relative_to(run_dir.resolve()).as_posix()
        except ValueError:
            rel = None
        if rel is None or manifest is None or not manifest.owned_unchanged(rel):
            blocked.append(str(p))
    if blocked:
        raise RunFolderError(f"these files are not floodsph's (or were changed since it wrote them), so they are not "
                             f"replaced: {', '.join(blocked)}; move them away or give another --out")


def rebuild_maps(run_dir: Path, png: bool = False, out_dir: Path | None = None, log=print) -> dict:
    """Rebuild the maps of the run in ``run_dir`` from its complete frames (the run's [maps], or its defaults
    when the run had none) into ``out_dir`` (default ``run_dir/maps``); returns the summary of the maps
    (the "maps" entry a run's summary.json has, ``source`` "frames"). Every frame is one sample, so the
    maxima and arrival times are resolved to the frames' interval, coarser than a run's own maps: the
    log, the GeoTIFF tags and the CSV comment say so. ``png``: also the pictures. Raises
    :class:`RunFolderError` (or ValueError) before anything is written if the folder or a target cannot be used."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise RunFolderError(f"{run_dir} is not a folder: give a run folder written by 'floodsph run'")
    cfg = read_run_config(run_dir)
    spec = cfg.maps if cfg.maps is not None else Maps()
    frames, damaged = scan_frames(run_dir)
    for p, reason in damaged:
        log(f"floodsph: skipping the damaged frame {p} ({reason})")
    if not frames:
        raise RunFolderError(f"{run_dir} holds no complete frames (frames/frame_*.h5) to build maps from")
    manifest = RunManifest.load(run_dir)
    target = Path(out_dir) if out_dir is not None else run_dir / MAPS_DIR
    names = map_file_names(cfg.dim, png)
    _targets(run_dir, target, names, manifest, out_dir is None)
    grid = MapGrid.from_config(cfg)
    site = SiteFrame.from_config(cfg)
    first = read_frame(frames[0][2])
    h, dx = float(first["h"]), float(first["dx"])
    sampler = water_sampler(cfg, grid, h, dx)
    state = MapState(grid.size)
    state.bed = sampler.bed(first["position"], first["mass"], first["density"], first["kind"])
    times = []
    for _, t, path in frames:
        f = first if path == frames[0][2] else read_frame(path)
        depth, speed = sample_columns(sampler, state.bed, f["position"], f["mass"], f["density"], f["velocity"],
                                      f["kind"])
        state.update(float(t), depth, speed, float(spec.wet_depth), spec.debris_factor)
        times.append(float(t))
    steps = np.diff(times)
    every = f"every {np.median(steps):.3g} s" if steps.size else "one frame"
    note = (f"rebuilt from {len(times)} frames ({every}, t = {times[0]:.6g} to {times[-1]:.6g} s): coarser in time "
            f"than maps sampled during a run (maps.interval)")
    log(f"floodsph maps: {note}")
    from floodsph.case.shapes import building_outlines

    outlines = building_outlines(cfg)
    files = write_maps(run_dir, state, grid, site, float(spec.wet_depth), spec.debris_factor, cfg.case.name, note,
                       manifest=manifest if _inside(target, run_dir) else None, log=log, out_dir=target, png=png,
                       source="frames", outlines=site_rings(outlines, site))
    out = summary_of(state, grid, float(spec.wet_depth))
    if outlines:
        out["buildings"] = building_summaries(state, grid, float(spec.wet_depth), outlines, float(spec.surroundings))
    out.update({"source": "frames", "frames": len(times), "wet_depth_m": float(spec.wet_depth),
                "debris_factor": spec.debris_factor, "crs": site.crs.to_string() if site.crs is not None else None,
                "files": files})
    return out


def _inside(path: Path, root: Path) -> bool:
    try:
        path.resolve().relative_to(root.resolve())
        return True
    except ValueError:
        return False
