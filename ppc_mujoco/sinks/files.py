"""How every output is written: under a name no other process uses, moved into place whole,
and, when the system refuses a write, one ``WriteError`` naming the file and the cause.

* ``temporary_path(path)``: ``DIR/STEM.<pid>-<random>SUFFIX.partial`` beside ``path``, created
  empty with ``O_EXCL``, so no two writers (in any process) ever share one; its writer
  holds a ``flock`` on it until ``commit`` or ``remove``. The ``.partial`` files a dead
  process left in that folder (its pid gone, no lock held, older than ``STALE_AFTER``) are
  removed first (``remove_stale``).
* ``commit(tmp, path)``: ``os.replace``, atomic within a filesystem: a reader sees the earlier
  file or the new one, never a mix; of two processes writing one name, the last to finish wins
  with its complete file.
* ``check_destination(path)``: refuse, before anything is written or moved, a destination
  that is a folder or not a regular file (a device, a FIFO) or whose folder is not writable.
* ``Earlier(path)``: the file at ``path`` before a commit, kept aside (a hard link beside it)
  so that a group of files is put in place together or not at all: every destination is
  checked and kept aside before the first move, ``restore`` puts the earlier file back (or
  removes the new one where there was none), ``drop`` forgets it once the last move is done
  (``simulation.engine.commit_all`` drives this over a run's sinks).
* ``write_error(path, exc)``: the ``WriteError`` of an ``OSError`` (the system's words, e.g.
  ``No space left on device``, ``File too large``, ``Permission denied``; a folder removed
  while it was written is said so).
* ``writing(path)``: a context in which an ``OSError`` becomes that ``WriteError``.
* ``atomic_write(path)``: an output written at once (a table, a figure, a scenario file, the
  schema): it appears whole or not at all, and a failure leaves the earlier file as it was.
* ``AppendFile``: an output written a piece at a time in place (a sweep's rows, which a resume
  continues): one writer at a time (a lock; a second is refused in one line), each piece
  flushed and fsync-ed; a failed write is cut back so that the file holds only whole pieces,
  which are kept (the error says so).

A writer of a new kind uses these; the command line turns every ``WriteError`` into one line
and exit code 4 (``cli.EXIT_WRITE_FAILED``).
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import re
import secrets
import shutil
import stat
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

from ..errors import WriteError

__all__ = ["temporary_path", "commit", "remove", "check_destination", "Earlier", "write_error", "writing", "atomic_write",
           "AppendFile", "PARTIAL", "remove_stale"]

#: The suffix of a file being written.
PARTIAL = ".partial"
#: A ``.partial`` file younger than this [s] is never taken for a dead process's.
STALE_AFTER = 2.0
#: The names ``temporary_path`` and ``Earlier`` give (``STEM.<pid>-<8 hex>[.earlier][SUFFIX].partial``).
_OURS = re.compile(r"\.(?P<pid>\d+)-[0-9a-f]{8}(?:\.earlier)?(?:\.[^./]*)?\.partial$")
#: The files this process writes, each with the descriptor that holds its lock.
_HELD: dict[str, int] = {}
_HELD_LOCK = threading.Lock()


def _hold(tmp: Path) -> None:
    """Hold a lock on ``tmp`` (this process writes it) until ``_release``."""
    fd = os.open(tmp, os.O_RDONLY | os.O_CLOEXEC)
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        return
    with _HELD_LOCK:
        old = _HELD.pop(str(tmp), None)
        _HELD[str(tmp)] = fd
    if old is not None:
        os.close(old)


def _release(tmp: Path | None) -> None:
    if tmp is None:
        return
    with _HELD_LOCK:
        fd = _HELD.pop(str(tmp), None)
    if fd is not None:
        with contextlib.suppress(OSError):
            os.close(fd)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # another user's process (EPERM): alive
        return True
    return True


def remove_stale(folder: Path) -> list[Path]:
    """Remove the ``.partial`` files of this package's writers in ``folder`` whose process is
    gone (a SIGKILL, a lost power): its pid not alive here, no lock held on the file (a
    writer on another machine sharing the folder holds one), older than ``STALE_AFTER``.
    Returns the files removed; never raises."""
    removed: list[Path] = []
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return removed
    now = time.time()
    for entry in entries:
        m = _OURS.search(entry.name)
        if m is None or int(m["pid"]) == os.getpid() or _alive(int(m["pid"])):
            continue
        try:
            if not entry.is_file(follow_symlinks=False) or now - entry.stat(follow_symlinks=False).st_mtime < STALE_AFTER:
                continue
            fd = os.open(entry.path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)
        except OSError:
            continue
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            os.unlink(entry.path)
            removed.append(Path(entry.path))
        except OSError:
            pass
        finally:
            os.close(fd)
    return removed


def write_error(path: str | Path, exc: OSError, note: str = "") -> WriteError:
    """``exc`` as a ``WriteError`` about ``path`` (a ``WriteError`` is returned as it is)."""
    if isinstance(exc, WriteError):
        return exc.noted(note) if note else exc
    path = Path(path)
    cause = exc.strerror or str(exc) or type(exc).__name__
    blocker = next((p for p in (path, *path.parents) if p.exists() and not p.is_dir()), None)
    if isinstance(exc, (FileExistsError, NotADirectoryError)) and blocker is not None:
        cause = f"{blocker} is a file, not a folder"
    elif isinstance(exc, FileNotFoundError) and not path.parent.is_dir():
        cause = f"its folder {path.parent} is gone (removed while it was being written?)"
    return WriteError(path, cause, note)


@contextlib.contextmanager
def writing(path: str | Path, note: str = "") -> Iterator[None]:
    """Within the block, an ``OSError`` is raised as ``write_error(path, exc, note)``."""
    try:
        yield
    except OSError as exc:
        raise write_error(path, exc, note) from None


def check_destination(path: str | Path) -> None:
    """Raise ``WriteError`` if a finished file could not be moved onto ``path``: it is a
    folder or something else than a regular file (a device, a FIFO, a socket), or its folder
    does not let this process create files. (What only the move can tell, an immutable file or
    a full directory, is found by ``Earlier`` or by the move itself.)"""
    path = Path(path)
    try:
        mode = os.lstat(path).st_mode
    except FileNotFoundError:
        mode = None
    except OSError as exc:
        raise write_error(path, exc) from None
    if mode is not None and stat.S_ISDIR(mode):
        raise WriteError(path, "it is a folder")
    if mode is not None and not (stat.S_ISREG(mode) or stat.S_ISLNK(mode)):
        raise WriteError(path, f"it is {_kind(mode)}, not a regular file")
    folder = path.parent
    if folder.is_dir() and not os.access(folder, os.W_OK | os.X_OK):
        raise WriteError(path, f"its folder {folder} is not writable (Permission denied)")


def _kind(mode: int) -> str:
    """What a file that is not a regular file is, in words."""
    for test, word in ((stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                       (stat.S_ISFIFO, "a FIFO (named pipe)"), (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return word
    return "not a regular file"


def temporary_path(path: str | Path) -> Path:
    """A new, empty file beside ``path`` that no other writer uses (its folder is made if
    missing); raises ``WriteError`` if it cannot be made or if ``path`` could not take the
    finished file (``check_destination``)."""
    path = Path(path)
    check_destination(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError) as exc:
        raise write_error(path, exc) from None
    except OSError as exc:  # /proc/x, a read-only mount: the folder cannot be made (it was never there)
        raise WriteError(path, f"cannot make its folder {path.parent}: {exc.strerror or exc}") from None
    with writing(path):
        remove_stale(path.parent)
        while True:
            tmp = path.with_name(f"{path.stem}.{os.getpid()}-{secrets.token_hex(4)}{path.suffix}{PARTIAL}")
            try:
                os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
            except FileExistsError:
                continue
            _hold(tmp)
            return tmp


def commit(tmp: Path, path: str | Path) -> None:
    """Move the finished ``tmp`` onto ``path`` (atomic; replaces an earlier file)."""
    with writing(path):
        os.replace(tmp, path)
    _release(tmp)


class Earlier:
    """The file at ``path`` before a commit of several files, kept aside until every new file
    is in place (see the module's docstring). Making one checks the destination
    (``check_destination``) and, if a file is there, hard-links it to a temporary name beside
    it, or copies it where links are refused; raises ``WriteError`` naming ``path``."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.kept: Path | None = None
        check_destination(self.path)
        if not os.path.lexists(self.path):
            return
        with writing(self.path):
            while True:
                aside = self.path.with_name(f"{self.path.stem}.{os.getpid()}-{secrets.token_hex(4)}.earlier"
                                            f"{self.path.suffix}{PARTIAL}")
                try:
                    os.link(self.path, aside, follow_symlinks=False)
                except FileExistsError:
                    continue
                except OSError:  # no hard links on this filesystem (or not for this file): a copy
                    try:
                        shutil.copy2(self.path, aside, follow_symlinks=False)
                    except BaseException:
                        remove(aside)
                        raise
                _hold(aside)
                self.kept = aside
                return

    def restore(self) -> None:
        """Undo the move onto ``path``: the earlier file back in place, or, where there was
        none, the new file removed; raises ``WriteError`` if the system refuses."""
        with writing(self.path, "the earlier file could not be put back"):
            if self.kept is not None:
                os.replace(self.kept, self.path)
                _release(self.kept)
                self.kept = None
            else:
                with contextlib.suppress(FileNotFoundError):
                    os.unlink(self.path)

    def drop(self) -> None:
        """Forget the earlier file (its link removed; quietly)."""
        remove(self.kept)
        self.kept = None


def remove(tmp: Path | None) -> None:
    """Remove an unfinished file (quietly: it may be gone with its folder)."""
    if tmp is not None:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        _release(tmp)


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


class AppendFile:
    """An output written a piece at a time, in place, by one writer at a time (a sweep's rows,
    which a resume continues, so they live under their own name from the first row).

    Opening takes an exclusive ``flock`` on the file: a second writer (another process
    writing the same rows) is refused with one ``WriteError`` line, and the lock goes with the
    process that holds it (a SIGKILL included). Each ``write`` is one piece, flushed and
    ``fsync``-ed; a write the system refuses is cut back, so that the file ends after the
    last whole piece, and raised as a ``WriteError`` saying how many pieces are kept there.
    ``what`` names a piece in that message (``rows``)."""

    def __init__(self, path: str | Path, *, keep: int = 0, what: str = "rows"):
        """Open ``path`` (made if missing, with its folder) and cut it to its first ``keep``
        bytes (0: a new file's content; more: continue after them)."""
        self.path = Path(path)
        self.what = what
        self.pieces = 0
        with writing(self.path):
            self.path.parent.mkdir(parents=True, exist_ok=True)
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o666)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                os.close(fd)
                raise WriteError(self.path, "another process is writing it (it holds the file's lock)",
                                 "wait for it to end, or give another --rows") from None
            os.ftruncate(fd, keep)
            os.lseek(fd, keep, os.SEEK_SET)
        self._fd: int | None = fd
        self._size = keep

    def write(self, data: bytes) -> None:
        if self._fd is None:
            raise ValueError(f"{self.path}: written after it was closed")
        view = memoryview(data)
        try:
            while view:
                view = view[os.write(self._fd, view):]
            os.fsync(self._fd)
        except OSError as exc:
            with contextlib.suppress(OSError):
                os.ftruncate(self._fd, self._size)
            self.close()
            kept = (f"the {self.pieces} pieces of {self.what} written before are kept in it, whole" if self.pieces
                    else f"no {self.what} were written")
            raise write_error(self.path, exc, kept) from None
        self._size += len(data)
        self.pieces += 1

    def close(self) -> None:
        """Close (and so unlock) the file."""
        if self._fd is not None:
            with contextlib.suppress(OSError):
                os.close(self._fd)
            self._fd = None
