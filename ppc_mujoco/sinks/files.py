"""How every output is written: under a name no other process uses, moved into place whole,
and, when the system refuses a write, one ``WriteError`` naming the file and the cause.

* ``temporary_path(path)``: ``DIR/STEM.<pid>-<random>SUFFIX.partial`` beside ``path``, created
  empty with ``O_EXCL``, so no two writers (in any process) ever share one.
* ``commit(tmp, path)``: ``os.replace``, atomic within a filesystem: a reader sees the earlier
  file or the new one, never a mix; of two processes writing one name, the last to finish wins
  with its complete file.
* ``write_error(path, exc)``: the ``WriteError`` of an ``OSError`` (the system's words, e.g.
  ``No space left on device``, ``File too large``, ``Permission denied``; a folder removed
  while it was written is said so).
* ``writing(path)``: a context in which an ``OSError`` becomes that ``WriteError``.
* ``atomic_write(path)``: an output written at once (a table, a figure, a scenario file, the
  schema): it appears whole or not at all, and a failure leaves the earlier file as it was.
* ``RowFile``: an output written a piece at a time (a sweep's rows): each piece is flushed; a
  failed write is cut back so that the file holds only whole pieces, which are kept (the
  error names where); ``commit`` moves it into place.

A writer of a new kind uses these; the command line turns every ``WriteError`` into one line
and exit code 4 (``cli.EXIT_WRITE_FAILED``).
"""

from __future__ import annotations

import contextlib
import os
import secrets
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

from ..errors import WriteError

__all__ = ["temporary_path", "commit", "remove", "write_error", "writing", "atomic_write", "RowFile", "PARTIAL"]

#: The suffix of a file being written.
PARTIAL = ".partial"


def write_error(path: str | Path, exc: OSError, note: str = "") -> WriteError:
    """``exc`` as a ``WriteError`` about ``path`` (a ``WriteError`` is returned as it is)."""
    if isinstance(exc, WriteError):
        return exc.noted(note) if note else exc
    path = Path(path)
    cause = exc.strerror or str(exc) or type(exc).__name__
    if isinstance(exc, FileNotFoundError) and not path.parent.is_dir():
        cause = f"its folder {path.parent} is gone (removed while it was being written?)"
    return WriteError(path, cause, note)


@contextlib.contextmanager
def writing(path: str | Path, note: str = "") -> Iterator[None]:
    """Within the block, an ``OSError`` is raised as ``write_error(path, exc, note)``."""
    try:
        yield
    except OSError as exc:
        raise write_error(path, exc, note) from None


def temporary_path(path: str | Path) -> Path:
    """A new, empty file beside ``path`` that no other writer uses (its folder is made if
    missing); raises ``WriteError`` if it cannot be made."""
    path = Path(path)
    with writing(path):
        path.parent.mkdir(parents=True, exist_ok=True)
        while True:
            tmp = path.with_name(f"{path.stem}.{os.getpid()}-{secrets.token_hex(4)}{path.suffix}{PARTIAL}")
            try:
                os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
            except FileExistsError:
                continue
            return tmp


def commit(tmp: Path, path: str | Path) -> None:
    """Move the finished ``tmp`` onto ``path`` (atomic; replaces an earlier file)."""
    with writing(path):
        os.replace(tmp, path)


def remove(tmp: Path | None) -> None:
    """Remove an unfinished file (quietly: it may be gone with its folder)."""
    if tmp is not None:
        with contextlib.suppress(OSError):
            os.unlink(tmp)


@contextlib.contextmanager
def atomic_write(path: str | Path, mode: str = "w", **kwargs: Any) -> Iterator[IO[Any]]:
    """``open(path, mode)`` for an output written at once: the data go to a temporary file
    that replaces ``path`` when the block ends; on any failure it is removed, ``path`` keeps
    what it held, and an ``OSError`` is raised as a ``WriteError``."""
    path = Path(path)
    tmp = temporary_path(path)
    try:
        with writing(path, f"{path} is left as it was"):
            with open(tmp, mode, **kwargs) as f:
                yield f
            commit(tmp, path)
    except BaseException:
        remove(tmp)
        raise


class RowFile:
    """A text output written a piece at a time (``write``), each piece flushed to the file, under
    a temporary name; ``commit`` moves it onto ``path``.

    A write the system refuses is cut back (the file then ends after the last whole piece) and
    raised as a ``WriteError`` that says where the pieces written so far are kept; ``path``
    itself is left as it was. ``what`` names a piece in that message (``rows``)."""

    def __init__(self, path: str | Path, *, what: str = "rows"):
        self.path = Path(path)
        self.what = what
        self.tmp = temporary_path(self.path)
        self.pieces = 0
        self._size = 0
        self._fd: int | None = None
        with writing(self.path):
            self._fd = os.open(self.tmp, os.O_WRONLY | os.O_TRUNC)

    def write(self, text: str) -> None:
        if self._fd is None:
            raise ValueError(f"{self.path}: written after it was closed")
        raw = text.encode()
        data = memoryview(raw)
        try:
            while data:
                data = data[os.write(self._fd, data):]
        except OSError as exc:
            with contextlib.suppress(OSError):
                os.ftruncate(self._fd, self._size)
            self.close()
            kept = (f"the {self.pieces} {self.what} written before are kept in {self.tmp}" if self.pieces
                    else f"nothing was written ({self.tmp} removed)")
            if not self.pieces:
                remove(self.tmp)
            raise write_error(self.path, exc, f"{kept}; {self.path} is left as it was") from None
        self._size += len(raw)
        self.pieces += 1

    def close(self) -> None:
        if self._fd is not None:
            with contextlib.suppress(OSError):
                os.close(self._fd)
            self._fd = None

    def commit(self) -> None:
        """Close and move into place."""
        self.close()
        commit(self.tmp, self.path)

    def abort(self) -> None:
        """Close and remove the temporary file."""
        self.close()
        remove(self.tmp)
