"""Atomic files: written to a hidden temporary name in the same folder, fsynced and renamed, so
a reader (or a resumed run after a crash) sees a file either complete or absent."""

from __future__ import annotations

import json
import os
import signal
from collections.abc import Callable
from pathlib import Path
from typing import Any

#: Test hook: kill -9 this process right before renaming the file of this name into place
#: (its temp file written and fsynced): the worst moment for a crash.
_CRASH_BEFORE_RENAME = os.environ.get("_SYNSTAND_CRASH_BEFORE_RENAME", "")


def fsync_dir(d: Path) -> None:
    """Flush a folder's entries (a rename in it) to disk."""
    fd = os.open(d, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def temp_path(path: Path) -> Path:
    """The hidden temporary name `path` is written under before the rename."""
    return path.parent / f".{path.name}.{os.getpid()}.tmp"


def atomic_write(path: Path, write: Callable[[Path], Any]) -> None:
    """Write via a hidden temp name in the same folder, fsync, rename, fsync the folder."""
    tmp = temp_path(path)
    try:
        write(tmp)
        fd = os.open(tmp, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        if _CRASH_BEFORE_RENAME and _CRASH_BEFORE_RENAME == path.name:  # crash tests only
            os.kill(os.getpid(), signal.SIGKILL)
        os.replace(tmp, path)
    except OSError as e:  # disk full, read-only, …: one line naming the file, no temp file left
        tmp.unlink(missing_ok=True)
        raise OSError(e.errno, f"cannot write {path}: {e.strerror or e}") from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    fsync_dir(path.parent)


def write_text(path: Path, text: str) -> None:
    """`path` ← `text`, atomically."""
    atomic_write(path, lambda p: p.write_text(text))


def write_json(path: Path, obj: Any) -> None:
    """`path` ← `obj` as indented, key-sorted JSON, atomically."""
    write_text(path, json.dumps(obj, indent=1, sort_keys=True) + "\n")
