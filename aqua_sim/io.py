"""Atomic writes, shared by every writer of aqua-sim (datasets, trajectories, checkpoints,
reports).

A file is written under a hidden temporary name in its destination folder, flushed to disk and
renamed into place (``os.replace``), so a name that looks complete always holds a complete
file; a killed process leaves at most ``.*.tmp`` files, which never match a real file's name.
"""

from __future__ import annotations

import contextlib
import json
import os
from collections.abc import Iterator
from pathlib import Path


def temporary_path(dest: Path) -> Path:
    """Hidden sibling of ``dest`` for writing; ``*.tmp`` never matches a real file pattern."""
    return dest.with_name(f".{dest.name}.{os.getpid()}.tmp")


@contextlib.contextmanager
def atomic_open(dest: str | os.PathLike, mode: str = "wb") -> Iterator:
    """Open a temporary file that replaces ``dest`` when the block completes, or vanishes."""
    dest = Path(dest)
    dest.parent.mkdir(parents=True, exist_ok=True)
    tmp = temporary_path(dest)
    try:
        text_args = {} if "b" in mode else {"encoding": "utf-8", "newline": "\n"}
        with open(tmp, mode, **text_args) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, dest)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_text(dest: str | os.PathLike, text: str) -> None:
    """Write ``text`` (UTF-8, ``\\n`` line ends) to ``dest`` atomically."""
    with atomic_open(dest, "w") as f:
        f.write(text)


def write_bytes(dest: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``dest`` atomically."""
    with atomic_open(dest, "wb") as f:
        f.write(data)


def write_json(dest: str | os.PathLike, obj) -> None:
    """Write ``obj`` as indented JSON (NaN refused) to ``dest`` atomically."""
    write_text(dest, json.dumps(obj, indent=2, sort_keys=False, allow_nan=False) + "\n")


def fsync_file(path: str | os.PathLike) -> None:
    """Flush a file another library wrote (e.g. an MP4 by PyAV) before it is renamed."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
