"""ForceRecorder: the force and moment of the fluid on named walls, sampled during a run, one atomic CSV each."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from floodsph.output.atomic import recorded
from floodsph.output.series import Series
from floodsph.particles import KIND_WALL, ParticleSet
from floodsph.physics.forces import pair_constants
from floodsph.physics.viscosity import VISC_LAMINAR_SPS, sps_stress
from floodsph.physics.wall_loads import wall_forces

FORCES_DIR = "forces"
#: the CSV columns of a [[force]] in 2D (per metre of width; the moment about the y axis) and in 3D
FORCE_COLUMNS = {2: ["time_s", "fx_n", "fz_n", "my_nm"],
                 3: ["time_s", "fx_n", "fy_n", "fz_n", "mx_nm", "my_nm", "mz_nm"]}


def force_csv(name: str) -> str:
    """The run-folder path of the CSV of a load: a [[force]] ``name`` → forces/<name>.csv; a building's
    part name "<wall name>/<value>" (a [[force]] with walls = ["<wall name>/*"]) → forces/<wall name>/<value>.csv."""
    return f"{FORCES_DIR}/{name}.csv"


def moments(pos: np.ndarray, force: np.ndarray, point: np.ndarray) -> np.ndarray:
    """Σ (x − point) × F over the rows [N m]: (m_x, m_y, m_z) in 3D; in 2D, with (x, z) coordinates and
    F = (F_x, F_z), the moment about the y axis, (m_y,) = (Σ (z − z_p) F_x − (x − x_p) F_z,)."""
    r = pos - point
    if pos.shape[1] == 2:
        return np.array([np.sum(r[:, 1] * force[:, 0] - r[:, 0] * force[:, 1])])
    return np.cross(r, force).sum(axis=0)


class _Load:
    """One CSV's load: the particles of the [[wall]] indices ``walls`` and of the named parts ``parts`` (indices
    into Case.part_names); ``name`` is its CSV's (:func:`force_csv`), ``what`` says what it sums."""

    def __init__(self, spec, name: str, walls: list[int], parts: list[int], what: str, dim: int):
        self.name = name
        self.walls, self.parts = walls, parts
        self.point = np.asarray(spec.moment_point if spec.moment_point is not None else [0.0] * dim, float)
        self.columns = FORCE_COLUMNS[dim]
        at = ", ".join(f"{c:g}" for c in self.point)
        width = " per metre of width" if dim == 2 else ""
        self.comment = (f"# floodsph force {self.name}: the fluid's load on {what}; time "
                        f"[s], force [N{width}], moment about ({at}) m [N m{width}] (pressure and viscous pair "
                        "terms of the momentum equation, received by the wall particles)")
        self.series = Series(self.comment, self.columns)

    def mask(self, owner: np.ndarray, part: np.ndarray) -> np.ndarray:
        """Which of the particles with walls ``owner`` and parts ``part`` this load sums."""
        return np.isin(owner, self.walls) | np.isin(part, self.parts)


def loads_of(spec, walls: list, part_names: list[str], dim: int) -> list[_Load]:
    """The loads of one [[force]] ``spec``: one on all its walls (its CSV forces/<name>.csv), or, with
    "<wall name>/*" items, one per named part of each such wall (forces/<wall name>/<value>.csv)."""
    each = spec.per_part_walls()
    if not each:
        return [_Load(spec, spec.name, [j for j, w in enumerate(walls) if w.name in spec.walls], [],
                      f"the walls {', '.join(spec.walls)}", dim)]
    return [_Load(spec, part, [], [k], f"building {part} ([[force]] {spec.name})", dim)
            for wall in each for k, part in enumerate(part_names) if part.startswith(wall + "/")]


def _by_id(values: np.ndarray, ident: np.ndarray) -> np.ndarray:
    """``values`` [ident] for the particle ids ``ident``, −1 for an id past its end (a particle added later)."""
    if values.size == 0:
        return np.full(len(ident), -1, np.int64)
    return np.where(ident < values.size, values[np.minimum(ident, values.size - 1)], -1)


class ForceRecorder:
    """Samples the [[force]] entries of a case and keeps ``run_dir/forces/<name>.csv`` for each (columns
    :data:`FORCE_COLUMNS`), rewritten atomically at each :meth:`flush`.

    At a sample the wall particles of the named walls (``case.wall_owner``, by particle id) receive the
    force of :func:`floodsph.physics.wall_loads.wall_forces`, on a
    :class:`~floodsph.sampling.snapshot.SortedSnapshot` of the state; each entry sums it over its walls,
    and the moment of each particle's force about ``moment_point``. An entry with "<wall name>/*" items
    sums it per building instead (``case.wall_part``, ``case.part_names``): one CSV
    forces/<wall name>/<value>.csv each, none under its own name. ``resume``: the rows before the
    resume time are kept. :meth:`summary` gives the peaks of every column (the ``"forces"`` entry of
    summary.json).
    """

    def __init__(self, run_dir: Path, case, snapshot, resume: bool = False, manifest=None):
        cfg = case.config
        self.dir = Path(run_dir) / FORCES_DIR
        self.run_dir = Path(run_dir)
        self.manifest = manifest
        self.dim = case.constants.dim
        self.snapshot = snapshot
        self.consts = pair_constants(case.constants)
        self.owner = np.asarray(case.wall_owner, np.int64)
        self.part = np.asarray(getattr(case, "wall_part", np.zeros(0, np.int64)), np.int64)
        part_names = list(getattr(case, "part_names", []))
        self.loads = [load for f in cfg.force for load in loads_of(f, cfg.wall, part_names, self.dim)]
        #: [[wall]] indices summed, whole or by part (the wall of each part: the name before its "/")
        wall_of = {w.name: j for j, w in enumerate(cfg.wall) if w.name is not None}
        self._walls_wanted = sorted({j for load in self.loads for j in load.walls}
                                    | {wall_of[part_names[k].split("/", 1)[0]] for load in self.loads
                                       for k in load.parts})
        self._tau = np.zeros((0, 3 if self.dim == 2 else 6))
        self._unwritten = False
        for load in self.loads:  # forces/, and forces/<wall name>/ for the buildings
            self.path(load.name).parent.mkdir(parents=True, exist_ok=True)
        if resume:
            for load in self.loads:
                load.series.load(self.path(load.name))

    def path(self, name: str) -> Path:
        return self.run_dir / force_csv(name)

    def record(self, time: float, particles: ParticleSet, write: bool = True) -> dict[str, list[float]]:
        """Sample every entry at simulated time ``time`` [s]; returns {name: row}. ``write``: rewrite the
        CSVs now (else at :meth:`flush`)."""
        if not self.loads:
            return {}
        snap = self.snapshot.take(time, particles)
        p = snap.particles
        n = p.n
        ident = p.ident[:n]
        owner = _by_id(self.owner, ident)
        owner[p.kind[:n] != KIND_WALL] = -1
        walls = np.flatnonzero(np.isin(owner, self._walls_wanted))
        part = _by_id(self.part, ident[walls])
        state = snap.rate_state(self._sps_tau(snap))
        force = np.zeros((len(walls), self.dim))
        wall_forces(state, walls, snap.cell_list.as_tuple(), self.consts, force)
        out = {}
        for load in self.loads:
            mine = load.mask(owner[walls], part)
            f = force[mine]
            row = [float(time), *(float(v) for v in f.sum(axis=0)),
                   *(float(v) for v in moments(p.pos[walls[mine]], f, load.point))]
            load.series.add(row)
            out[load.name] = row
        self._unwritten = True
        if write:
            self.flush()
        return out

    def _sps_tau(self, snap) -> np.ndarray:
        """The SPS τ/ρ² of the snapshot's particles with "laminar_sps" (the rate loops' pre-pass), else empty."""
        if self.consts.visc_mode != VISC_LAMINAR_SPS:
            return self._tau
        n = snap.particles.n
        tau = np.zeros((snap.particles.capacity, self._tau.shape[1]))
        sps_stress(snap.rate_state(tau), n, snap.cell_list.as_tuple(), self.consts, self.dim, tau)
        return tau

    def flush(self) -> None:
        """Rewrite every force CSV (atomically) with the rows sampled so far, if any is not written yet."""
        if not self.loads or not self._unwritten:
            return
        with recorded(self.manifest, *(self.path(load.name) for load in self.loads)):
            for load in self.loads:
                load.series.write(self.path(load.name))
        self._unwritten = False

    def close(self) -> None:
        """Write the rows sampled since the last flush."""
        self.flush()

    def summary(self) -> dict:
        """{name: {"csv": path, "samples": count, column: {"max", "time_max_s", "min", "time_min_s"}, …,
        "magnitude_n": {"max", "time_max_s"}}} over the rows kept (a resumed run's earlier rows included)."""
        out = {}
        for load in self.loads:
            rows = load.series.rows
            entry: dict = {"csv": force_csv(load.name), "samples": len(rows)}
            if rows:
                data = np.asarray(rows)
                t = data[:, 0]
                for k, col in enumerate(load.columns[1:], start=1):
                    i, j = int(np.argmax(data[:, k])), int(np.argmin(data[:, k]))
                    entry[col] = {"max": float(data[i, k]), "time_max_s": float(t[i]),
                                  "min": float(data[j, k]), "time_min_s": float(t[j])}
                mag = np.linalg.norm(data[:, 1:1 + self.dim], axis=1)
                i = int(np.argmax(mag))
                entry["magnitude_n"] = {"max": float(mag[i]), "time_max_s": float(t[i])}
            out[load.name] = entry
        return out
