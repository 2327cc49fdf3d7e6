"""Export a built-in case as an editable TOML file: the shipped file verbatim, comments included.

``floodsph cases --dump NAME [FILE]`` calls :func:`dump_builtin_case`. It never overwrites: a FILE
that exists (a file, a folder, a link), or one below a file, is refused before anything is written,
with a free name to use instead.
"""

from __future__ import annotations

import os
from pathlib import Path

from .load import builtin_cases


class CaseDumpRefused(ValueError):
    """The case cannot be dumped (unknown name, or a FILE that cannot be written); nothing was written."""


def builtin_case_text(name: str) -> str:
    """The shipped TOML file of the built-in case ``name``, exactly as it is in the package."""
    cases = builtin_cases()
    if name not in cases:
        raise CaseDumpRefused(f"{name!r} is not a built-in case (built-in: {', '.join(cases) or 'none'}; "
                              f"list them with 'floodsph cases')")
    return cases[name][0].read_text(encoding="utf-8")


def free_name_beside(path: Path) -> Path:
    """The first of ``stem-2.suffix``, ``stem-3.suffix``, … next to ``path`` that does not exist."""
    n = 2
    while True:
        candidate = path.with_name(f"{path.stem}-{n}{path.suffix}")
        if not os.path.lexists(candidate):
            return candidate
        n += 1


def check_dump_target(text: str, name: str) -> Path:
    """The path to write the dump to, or :class:`CaseDumpRefused`: an existing path, or a path below a file.
    A folder (an existing one, or a path ending in a separator, created) gets the case as ``<name>.toml``
    inside it, beside its data files."""
    path = Path(text)
    if text.endswith(("/", "\\")) or path.is_dir():
        path = path / f"{name}.toml"
    for parent in path.parents:
        if parent.exists():
            if not parent.is_dir():
                raise CaseDumpRefused(f"{text!r} cannot be written: {str(parent)!r} is a file, not a folder")
            break
    if os.path.lexists(path):
        raise CaseDumpRefused(f"{str(path)!r} already exists and floodsph never overwrites a file; "
                              f"choose another name, e.g. {str(free_name_beside(path))!r}")
    return path


def companion_files(name: str) -> list[Path]:
    """The shipped files the built-in case ``name`` names relative to itself (its SWMM network, the data
    files of its walls and fluid blocks: load.DATA_FILE_FIELDS), as paths relative to its folder."""
    import tomllib

    from floodsph.config.load import DATA_FILE_FIELDS

    data = tomllib.loads(builtin_cases()[name][0].read_text(encoding="utf-8"))
    names = [(data.get("coupling") or {}).get("swmm")]
    for section in ("wall", "fluid"):
        names += [entry.get(k) for entry in data.get(section, []) if isinstance(entry, dict) for k in DATA_FILE_FIELDS]
    out: list[Path] = []
    for n in names:
        if isinstance(n, str) and not Path(n).is_absolute() and Path(n) not in out:
            out.append(Path(n))
    return out


def _write_new(path: Path, data: bytes, target: str) -> None:
    """Create ``path`` exclusively with ``data``; a half-written file (ours) is removed."""
    try:
        f = open(path, "xb")
    except FileExistsError:
        raise CaseDumpRefused(f"{target!r} already exists and floodsph never overwrites a file; "
                              f"choose another name, e.g. {str(free_name_beside(path))!r}") from None
    try:
        with f:
            f.write(data)
    except BaseException:
        path.unlink(missing_ok=True)
        raise


def dump_builtin_case(name: str, target: str) -> Path:
    """Write the built-in case ``name`` verbatim to the new file ``target`` (its missing folders
    are created), with the files it names beside it (a coupled case's SWMM network, under its own
    name; one already there with the same content is kept), and return the case file's path.

    Every check happens before anything is written; the files are created exclusively, so a file that
    appears meanwhile is not overwritten either.
    """
    text = builtin_case_text(name)
    path = check_dump_target(target, name)
    companions = []
    folder = builtin_cases()[name][0].parent
    for rel in companion_files(name):
        src, dst = folder / rel, path.parent / rel
        data = src.read_bytes()
        if os.path.lexists(dst):
            if dst.is_file() and dst.read_bytes() == data:
                continue
            raise CaseDumpRefused(f"the case needs its file {str(rel)!r} beside it, but {str(dst)!r} already "
                                  "exists with other content and floodsph never overwrites a file; dump the case "
                                  "into another folder")
        companions.append((dst, data))
    path.parent.mkdir(parents=True, exist_ok=True)
    for dst, _ in companions:
        dst.parent.mkdir(parents=True, exist_ok=True)
    written = []
    try:
        for dst, data in companions:
            _write_new(dst, data, str(dst))
            written.append(dst)
        _write_new(path, text.encode("utf-8"), target)
    except BaseException:
        for dst in written:
            dst.unlink(missing_ok=True)
        raise
    return path
