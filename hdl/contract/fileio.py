"""Atomic file writes: a reader never sees a half-written file, and a failed write
leaves the old file as it was."""

import os
import tempfile
from pathlib import Path

from .errors import MbaError

__all__ = ["atomic_write_bytes", "atomic_write_text"]


def atomic_write_bytes(path, data):
    path = Path(path)
    directory = path.parent if str(path.parent) else Path(".")
    try:
        directory.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=directory, prefix=f".{path.name}.", suffix=".tmp")
    except OSError as exc:
        raise MbaError(f"cannot write {path}: {exc.strerror}") from None
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException as exc:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        if isinstance(exc, OSError):
            raise MbaError(f"cannot write {path}: {exc.strerror}") from None
        raise


def atomic_write_text(path, text):
    atomic_write_bytes(path, text.encode("utf-8"))
