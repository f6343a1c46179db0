"""Writing a file so that it is whole or absent: a temporary file beside it, renamed into
place when it is complete (``os.replace`` is atomic on one file system), removed otherwise.
Readers never see half a file, and a failed write never destroys the file that was there."""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from typing import IO


def publish(tmp: str, path: str) -> None:
    """Give a finished temporary file the ordinary permissions (the umask's) and move it into
    place atomically."""
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    os.replace(tmp, path)


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, suffix: str = ".partial") -> Iterator[str]:
    """A temporary path beside ``path`` (an empty file) for a writer that takes a path; it
    becomes ``path`` when the block ends normally, and is removed when it raises.

    Raises OSError when the temporary file cannot be created (a directory that does not
    exist or cannot be written)."""
    path = os.fspath(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{os.path.basename(path)}.", suffix=suffix,
                               dir=os.path.dirname(os.path.abspath(path)))
    os.close(fd)
    try:
        yield tmp
        publish(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike, mode: str = "w", **kw) -> Iterator[IO]:
    """``open`` for writing, whole or absent: the data reaches the disk (fsync) before the
    file takes the name ``path``."""
    with atomic_path(path) as tmp, open(tmp, mode, **kw) as fh:
        yield fh
        fh.flush()
        os.fsync(fh.fileno())
