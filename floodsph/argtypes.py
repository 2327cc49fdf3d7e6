"""Command-line argument types: finite and positive numbers, thread counts, output files and existing folders."""

from __future__ import annotations

import argparse
import math
from pathlib import Path


def _number(text: str, kind=float) -> float:
    try:
        value = kind(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not {'an integer' if kind is int else 'a number'}") from None
    if kind is float and not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return value


def finite_float(text: str) -> float:
    """A finite number (``nan`` and ``inf`` refused)."""
    return _number(text)


def positive_float(text: str) -> float:
    """A finite number > 0."""
    value = _number(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be > 0")
    return value


def positive_int(text: str) -> int:
    """An integer >= 1."""
    value = _number(text, int)
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r} must be an integer >= 1")
    return value


def thread_count(text: str) -> int | str:
    """``auto`` or a thread count from 1 to NUMBA_NUM_THREADS (floodsph.threads.check_thread_count)."""
    if text == "auto":
        return text
    from .threads import check_thread_count

    try:
        return check_thread_count(positive_int(text))
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def _no_file_above(path: Path, text: str) -> None:
    """Refuse a path below an existing file (its nearest existing ancestor must be a folder)."""
    for parent in path.parents:
        if parent.exists():
            if not parent.is_dir():
                raise argparse.ArgumentTypeError(f"{text!r} cannot be written: {str(parent)!r} is a file, not a folder")
            return


def output_file(text: str) -> Path:
    """A path a file can be written to: not an existing folder, and no part of it above is a file."""
    path = Path(text)
    if text.endswith(("/", "\\")) or path.is_dir():
        raise argparse.ArgumentTypeError(f"{text!r} is a folder; give the path of a file to write")
    _no_file_above(path, text)
    return path


def existing_folder(text: str) -> Path:
    """A folder that exists."""
    path = Path(text)
    if not path.exists():
        raise argparse.ArgumentTypeError(f"{text!r} does not exist")
    if not path.is_dir():
        raise argparse.ArgumentTypeError(f"{text!r} is a file, not a folder")
    return path


def output_folder(text: str) -> Path:
    """A folder to write into: it may not exist yet, but it is not a file and is not under one."""
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(f"{text!r} is a file, not a folder")
    _no_file_above(path, text)
    return path
