"""Bounded reads of input files: only a regular file (not a device, FIFO or folder: /dev/zero
never ends), at most a documented size, read without trusting the size the file reports; and
the content hash of a stored file (sha256 of its bytes, read in blocks)."""

from __future__ import annotations

import hashlib
import os
import stat
from pathlib import Path

from synstand._core import SynstandError

#: The largest text input read (spec, synergy, mapping file; as the core's model files: 64 MiB).
MAX_TEXT_BYTES = 64 << 20


#: The error classes of a bounded read: (any refusal, a missing file). The callers pass their
#: subclasses of synstand.errors (e.g. SweepSpecError, SweepSpecNotFoundError); this layer sits
#: below synstand.errors and knows only the base.
Errors = tuple[type[SynstandError], type[SynstandError]]
_BASE: Errors = (SynstandError, SynstandError)


def check_regular(path: Path, what: str, limit: int = MAX_TEXT_BYTES, errors: Errors = _BASE) -> int:
    """The size of `path` if it is a regular file of at most `limit` bytes, else an `errors[0]`
    naming `what`, the file and the limit (`errors[1]` if it does not exist). Symlinks are
    followed (their target is checked)."""
    error, missing = errors
    try:
        st = os.stat(path)
    except OSError as e:
        cls = missing if isinstance(e, FileNotFoundError) else error
        raise cls(f"cannot read {what} {path}: {e.strerror}") from None
    if not stat.S_ISREG(st.st_mode):
        raise error(f"cannot read {what} {path}: not a regular file")
    if st.st_size > limit:
        raise error(
            f"cannot read {what} {path}: {st.st_size} bytes, larger than the limit of {limit >> 20} MiB"
        )
    return st.st_size


def read_bytes_bounded(
    path: str | Path, what: str, limit: int = MAX_TEXT_BYTES, errors: Errors = _BASE
) -> bytes:
    """The bytes of the regular file `path` (at most `limit`; a file that grows past it while
    read is refused too)."""
    p = Path(path)
    check_regular(p, what, limit, errors)
    try:
        with open(p, "rb") as f:
            data = f.read(limit + 1)
    except OSError as e:
        raise errors[0](f"cannot read {what} {p}: {e.strerror}") from None
    if len(data) > limit:
        raise errors[0](f"cannot read {what} {p}: larger than the limit of {limit >> 20} MiB")
    return data


def read_text_bounded(
    path: str | Path, what: str, limit: int = MAX_TEXT_BYTES, errors: Errors = _BASE
) -> str:
    """The UTF-8 text of the regular file `path` (see `read_bytes_bounded`)."""
    data = read_bytes_bounded(path, what, limit, errors)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        raise errors[0](f"cannot read {what} {path}: not UTF-8 text") from None


def sha256_file(path: str | Path) -> str:
    """Hex sha256 of the file's bytes (read in 1 MiB blocks)."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while block := f.read(1 << 20):
            h.update(block)
    return h.hexdigest()
