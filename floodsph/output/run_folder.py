"""Run folders: which files in a folder are floodsph's, and the rules for writing a run into one.

This module owns the manifest ``floodsph-run.json`` at the top of a run folder. It is written
atomically, first, before any product, and lists every file floodsph writes there (paths relative
to the folder, ``/``-separated), each entered *before* the file is written (write-ahead: a crash
can leave a listed file that does not exist, or one whose hash is still ``null``, never an
unlisted floodsph file); after each complete write its sha256 and size [bytes] are recorded. A
later run into the folder deletes exactly the listed files whose content still matches (or that
have no hash yet), so a file of the user's, or one the user changed, is never deleted.

It also owns the checks ``floodsph run --out`` makes before anything is deleted or written
(:func:`check_run_folder`), the products a configuration will write (:func:`planned_products`),
the default folder name built from a sanitised case name (:func:`default_run_dir`) and the one
error class the command line reports with exit code 2 (:class:`RunFolderError`).
"""

from __future__ import annotations

import hashlib
import json
import os
import re
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

from floodsph.output.atomic import atomic_write_text

MANIFEST_NAME = "floodsph-run.json"
MANIFEST_FORMAT = "floodsph-run"
MANIFEST_VERSION = 1
CONFIG_NAME = "config.toml"
SUMMARY_NAME = "summary.json"
MASS_BALANCE_NAME = "mass_balance.csv"
_UNSAFE = re.compile(r"[^A-Za-z0-9._+-]")


class RunFolderError(ValueError):
    """A run folder that cannot be used as asked; the message names the path(s) and what to do.
    ``floodsph run`` and ``floodsph resume`` report it as ``error: …`` with exit code 2."""


def sanitize_case_name(name: str) -> str:
    """``name`` made safe as one folder name: letters, digits and ``._-+`` are kept, every other
    character becomes ``_``, leading dots are dropped; never empty (``"case"``)."""
    safe = _UNSAFE.sub("_", str(name)).lstrip(".")
    return safe or "case"


def default_run_dir(case_name: str, root: Path = Path("runs")) -> Path:
    """``root/<sanitised case name>``, or ``-2``, ``-3``… appended if that already holds files."""
    name = sanitize_case_name(case_name)
    candidate = Path(root) / name
    k = 2
    while candidate.exists() and (not candidate.is_dir() or any(candidate.iterdir())):
        candidate = Path(root) / f"{name}-{k}"
        k += 1
    return candidate


def file_digest(path: Path) -> tuple[str, int]:
    """(sha256 hex digest, size [bytes]) of a file's content."""
    h = hashlib.sha256()
    size = 0
    with open(path, "rb") as fh:
        while chunk := fh.read(1 << 20):
            h.update(chunk)
            size += len(chunk)
    return h.hexdigest(), size


# ----------------------------------------------------------------------------- what a run writes


def frame_count(cfg) -> int:
    """Frames a completed run of ``cfg`` writes: t = 0 plus one per scheduled output time."""
    from floodsph.output.schedule import OutputSchedule

    t = cfg.time
    return 1 + len(OutputSchedule(t.t_end, t.output_interval, t.output_times).times)


def force_names(cfg) -> list[str]:
    """The names of the loads the [[force]] entries of ``cfg`` record: an entry's own name, or with
    walls = ["<wall name>/*"] the name of each part of those walls (WallShape.part_names: its buildings)."""
    out = []
    for f in getattr(cfg, "force", ()):
        each = f.per_part_walls()
        if not each:
            out.append(f.name)
            continue
        from floodsph.case.shapes import wall_shapes  # the parts are the shapes' (a footprint file's buildings)

        out += [name for w, shape in zip(cfg.wall, wall_shapes(cfg)) if w.name in each for name in shape.part_names]
    return out


def frame_products(cfg, index: int) -> list[str]:
    """Relative paths written at output frame ``index`` of a run of ``cfg`` (frame files, the
    .pvd index, the gauge CSVs, mass_balance.csv and the maps' state)."""
    from floodsph.output.forces import force_csv
    from floodsph.output.gauges import GAUGES_DIR
    from floodsph.output.writers import FRAMES_DIR, PVD_NAME, VTK_DIR, frame_name

    out = []
    if cfg.output.hdf5:
        out.append(f"{FRAMES_DIR}/{frame_name(index, 'h5')}")
    if cfg.output.vtk:
        out += [f"{VTK_DIR}/{frame_name(index, 'vtu')}", PVD_NAME]
    out += [f"{GAUGES_DIR}/{g.name}.csv" for g in cfg.gauge]
    out += [force_csv(name) for name in force_names(cfg)]
    out.append(MASS_BALANCE_NAME)
    if getattr(cfg, "coupling", None) is not None:
        out.append(COUPLING_PRODUCTS[-2])  # exchange.csv, rewritten at every frame
    if getattr(cfg, "maps", None) is not None:
        from floodsph.output.maps import STATE_NAME

        out.append(STATE_NAME)  # the maxima so far, for resume
    return out


#: what a coupled run writes besides its frames: the copy of the SWMM input it ran, SWMM's report and
#: binary output, the exchange table and its figure (floodsph.output.exchange)
COUPLING_PRODUCTS = ("swmm.inp", "swmm.rpt", "swmm.out", "exchange.csv", "exchange.png")


def planned_products(cfg) -> list[str]:
    """Every relative path a complete run of ``cfg`` writes besides the manifest, in write order."""
    seen = {CONFIG_NAME: None}
    if getattr(cfg, "coupling", None) is not None:
        seen.update(dict.fromkeys(COUPLING_PRODUCTS))
    for index in range(frame_count(cfg)):
        seen.update(dict.fromkeys(frame_products(cfg, index)))
    if getattr(cfg, "maps", None) is not None:
        from floodsph.output.maps import map_products

        seen.update(dict.fromkeys(map_products(cfg)))
    seen[SUMMARY_NAME] = None
    return list(seen)


# ----------------------------------------------------------------------------- the manifest


def _inside(rel) -> bool:
    """True if ``rel`` is a relative path that stays inside the folder (no ``..``, not absolute)."""
    return (isinstance(rel, str) and bool(rel) and not Path(rel).is_absolute() and not os.path.isabs(rel)
            and ".." not in Path(rel).parts and "\\" not in rel)


class RunManifest:
    """The manifest of one run folder (see the module docstring); every change is saved at once.

    ``files`` maps a relative path to ``{"sha256": hex or None, "size": bytes or None}`` (None:
    entered, write not yet confirmed). Writers record through :meth:`writing`; nested ``writing``
    blocks (a whole output frame around its writers) save the manifest once on entry (only if a
    path is new or had a hash) and once when the outermost block ends.
    """

    def __init__(self, run_dir: Path, data: dict):
        self.run_dir = Path(run_dir)
        self.path = self.run_dir / MANIFEST_NAME
        self.header = {k: v for k, v in data.items() if k != "files"}
        self.files: dict[str, dict] = {e["path"]: {"sha256": e.get("sha256"), "size": e.get("size")}
                                       for e in data.get("files", [])}
        self._depth = 0
        self._touched: dict[str, None] = {}
        self.saves = 0  #: manifest writes so far (the overhead the tests and benchmarks look at)

    @classmethod
    def create(cls, run_dir: Path, case_name: str) -> "RunManifest":
        """A new, empty manifest for ``run_dir``, written at once (replacing an earlier one)."""
        from floodsph import __version__

        m = cls(run_dir, {"format": MANIFEST_FORMAT, "version": MANIFEST_VERSION, "floodsph_version": __version__,
                          "case": str(case_name),
                          "created": datetime.now(timezone.utc).isoformat(timespec="seconds"), "files": []})
        m.save()
        return m

    @classmethod
    def load(cls, run_dir: Path) -> "RunManifest | None":
        """The manifest of ``run_dir``; None if there is none; RunFolderError if it is not readable."""
        path = Path(run_dir) / MANIFEST_NAME
        if not path.exists():
            return None
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
            ok = (isinstance(data, dict) and data.get("format") == MANIFEST_FORMAT
                  and isinstance(data.get("files"), list)
                  and all(isinstance(e, dict) and _inside(e.get("path")) for e in data["files"]))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise RunFolderError(f"{path} cannot be read as a floodsph run manifest ({exc}); move it away "
                                 "or choose another folder") from None
        if not ok:
            raise RunFolderError(f"{path} is not a floodsph run manifest (format {MANIFEST_FORMAT!r}); move it "
                                 "away or choose another folder")
        if int(data.get("version", 0)) > MANIFEST_VERSION:
            raise RunFolderError(f"{path} has manifest version {data.get('version')}, newer than this floodsph "
                                 f"reads ({MANIFEST_VERSION}); use a newer floodsph or another folder")
        return cls(run_dir, data)

    def rel(self, path: str | os.PathLike) -> str:
        """``path`` (absolute, or relative to the working directory) as a manifest key."""
        p = Path(path)
        try:
            return p.relative_to(self.run_dir).as_posix()
        except ValueError:
            return Path(os.path.relpath(p.resolve(), self.run_dir.resolve())).as_posix()

    def save(self) -> None:
        """Rewrite the manifest atomically (durably: it is the write-ahead log of the folder)."""
        data = dict(self.header)
        data["files"] = [{"path": k, **v} for k, v in self.files.items()]
        atomic_write_text(self.path, json.dumps(data, indent=1) + "\n")
        self.saves += 1

    @contextmanager
    def writing(self, *paths: str | os.PathLike) -> Iterator[None]:
        """Enter ``paths`` (hash unknown) before the body writes them, record their sha256 and size after.

        Also after a failed body (an atomic write keeps the old file, which is floodsph's too);
        a path that does not exist afterwards is dropped from the list.
        """
        changed = False
        for rel in map(self.rel, paths):
            entry = self.files.get(rel)
            if entry is None or entry["sha256"] is not None:
                self.files[rel] = {"sha256": None, "size": None}
                changed = True
            self._touched[rel] = None
        if changed:
            self.save()
        self._depth += 1
        try:
            yield
        finally:
            self._depth -= 1
            if self._depth == 0:
                touched, self._touched = list(self._touched), {}
                for rel in touched:
                    p = self.run_dir / rel
                    if p.is_file():
                        sha, size = file_digest(p)
                        self.files[rel] = {"sha256": sha, "size": size}
                    else:
                        self.files.pop(rel, None)
                self.save()

    def write_text(self, path: Path, text: str) -> None:
        """An atomic text write recorded in the manifest."""
        with self.writing(path):
            atomic_write_text(path, text)

    def batched(self, callbacks: list[Callable], paths_of: Callable[[int], Iterable[str]]) -> Callable:
        """One frame callback running ``callbacks`` inside a single :meth:`writing` block of the
        relative paths ``paths_of(index)`` (so the manifest is saved twice per frame)."""
        def on_frame(index, time, particles):
            with self.writing(*(self.run_dir / rel for rel in paths_of(index))):
                for cb in callbacks:
                    cb(index, time, particles)
        return on_frame

    def owned_unchanged(self, rel: str) -> bool:
        """True if the listed ``rel`` is floodsph's as written: it has no confirmed hash yet (a
        crashed write) or its content still matches the recorded sha256 and size."""
        entry = self.files.get(rel)
        if entry is None:
            return False
        p = self.run_dir / rel
        if p.is_symlink() or not p.is_file():
            return False
        if entry["sha256"] is None:
            return True
        if entry.get("size") is not None and p.stat().st_size != entry["size"]:
            return False
        return file_digest(p)[0] == entry["sha256"]

    def frame_problem(self, path: Path) -> str | None:
        """Why the frame at ``path`` is not as floodsph recorded it (None: it matches, or no hash is known)."""
        entry = self.files.get(self.rel(path))
        if entry is None or entry["sha256"] is None:
            return None
        if file_digest(path)[0] != entry["sha256"]:
            return "its content differs from the sha256 recorded when floodsph wrote it"
        return None


# ----------------------------------------------------------------------------- run --out


@dataclass
class RunFolderPlan:
    """The outcome of :func:`check_run_folder`: what :meth:`prepare` will delete and where it writes."""

    run_dir: Path
    products: list[str]
    delete: list[str] = field(default_factory=list)  #: floodsph's unchanged files of an earlier run

    def prepare(self, case_name: str) -> RunManifest:
        """Create the folder, delete the earlier run's unchanged files (then the folders they leave
        empty) and write the new, empty manifest; returns it. Only call after the checks passed."""
        try:
            self.run_dir.mkdir(parents=True, exist_ok=True)
            dirs = set()
            for rel in self.delete:
                p = self.run_dir / rel
                p.unlink(missing_ok=True)
                dirs.update(q for q in p.parents if q != self.run_dir and self.run_dir in q.parents)
            for d in sorted(dirs, key=lambda q: len(q.parts), reverse=True):
                if d.is_dir() and not any(d.iterdir()):
                    d.rmdir()
            return RunManifest.create(self.run_dir, case_name)
        except OSError as exc:
            raise RunFolderError(f"cannot write the run folder {self.run_dir}: {exc.strerror or exc}") from None


def _listing(paths: list[str], limit: int = 8) -> str:
    shown = paths[:limit] + ([f"… ({len(paths) - limit} more)"] if len(paths) > limit else [])
    return ", ".join(shown)


def _check_location(run_dir: Path) -> None:
    """RunFolderError if ``run_dir`` is a file, lies under a file, or cannot be created or written."""
    if run_dir.exists() and not run_dir.is_dir():
        raise RunFolderError(f"{run_dir} is a file, not a folder: choose another --out")
    existing = run_dir
    while not existing.exists():
        if existing.is_symlink():
            raise RunFolderError(f"{existing} is a broken link: choose another --out")
        parent = existing.parent
        if parent == existing:
            break
        existing = parent
    if not existing.is_dir():
        raise RunFolderError(f"{run_dir} lies under {existing}, which is a file, not a folder: choose another --out")
    if not os.access(existing, os.W_OK | os.X_OK):
        what = "write into" if existing == run_dir else "create"
        raise RunFolderError(f"cannot {what} the run folder {run_dir}: {existing} is not writable")


def check_run_folder(run_dir: Path, products: list[str], case_file: Path | None = None,
                     overwrite: bool = False) -> RunFolderPlan:
    """Every check ``floodsph run --out run_dir`` makes before anything is deleted or written.

    ``products``: the relative paths the run writes (:func:`planned_products`); ``case_file``: the
    case file being read (never overwritten or deleted). The rules: a missing or empty folder is
    used; a folder with a manifest (an earlier floodsph run) is used after deleting that run's
    files, unless one of them was changed since floodsph wrote it; any other non-empty folder is
    refused unless ``overwrite``; and never is a product path a file floodsph did not write.
    Raises :class:`RunFolderError` naming the paths; returns the plan for :meth:`RunFolderPlan.prepare`.
    """
    run_dir = Path(run_dir)
    _check_location(run_dir)
    plan = RunFolderPlan(run_dir, list(products))
    manifest = None
    if run_dir.is_dir() and any(run_dir.iterdir()):
        manifest = RunManifest.load(run_dir)
        if manifest is None and not overwrite:
            raise RunFolderError(
                f"{run_dir} already holds files and no {MANIFEST_NAME}, so floodsph did not write it (or an older "
                "floodsph did): choose another --out (an empty or new folder), or pass --overwrite to write the run "
                "beside those files (floodsph still never deletes or replaces a file it did not write)")
    if case_file is not None:
        target = Path(case_file).resolve()
        listed = list(manifest.files) if manifest is not None else []
        if target in {(run_dir / rel).resolve() for rel in [*plan.products, *listed, MANIFEST_NAME]}:
            raise RunFolderError(
                f"the case file {case_file} is a file this run would replace in {run_dir}: copy it out of the "
                f"folder first (e.g. cp {case_file} case.toml) and run that copy, or choose another --out")
    if manifest is not None:
        changed = [rel for rel in manifest.files if (run_dir / rel).exists() and not manifest.owned_unchanged(rel)]
        if changed:
            raise RunFolderError(
                f"{run_dir} holds an earlier floodsph run, but these of its files were changed since floodsph wrote "
                f"them: {_listing(changed)}; move them out of the folder, or choose another --out")
        plan.delete = [rel for rel in manifest.files if (run_dir / rel).is_file()]
    deleted = set(plan.delete)
    clashes = []
    for rel in plan.products:
        p = run_dir / rel
        if rel not in deleted and (p.exists() or p.is_symlink()):
            clashes.append(rel)
            continue
        for parent in Path(rel).parents:
            q = run_dir / parent
            if parent != Path(".") and (q.is_symlink() or (q.exists() and not q.is_dir())):
                clashes.append(parent.as_posix())
    if clashes:
        raise RunFolderError(
            f"{run_dir} holds files floodsph did not write where this run writes its products: "
            f"{_listing(sorted(set(clashes)))}; move them out of the folder, or choose another --out")
    return plan
