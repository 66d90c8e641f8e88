"""Reading an input file, bounded: only a regular file is read (a folder, a device such as
``/dev/zero`` or ``/dev/null``, a FIFO or a socket is refused before it is opened, in words
that say which it is), and no more than a stated size.

The errors are ``OSError``s, the kind ``Path.read_text`` raises (``FileNotFoundError``,
``IsADirectoryError``, else an ``OSError`` whose ``strerror`` says what was found), so every
caller's one line (``FILE: cannot read: ...``) says it. A file larger than the limit is an
``OSError`` with ``errno.EFBIG``.

``LIMIT`` (4 MiB) bounds the YAML files (scenario, sweep, study, laws) and the small files
beside them; recordings and rows files are bounded by their own size (``limit=None``): a
regular file's size is known before it is read.
"""

from __future__ import annotations

import codecs
import errno
import os
import stat
from pathlib import Path
from typing import Optional

__all__ = ["LIMIT", "kind_of", "check_regular", "read_bytes", "read_text"]

#: The most a YAML input file (scenario, sweep, study) may hold [bytes].
LIMIT = 4 * 1024 * 1024


def kind_of(mode: int) -> str:
    """What a file of ``st_mode`` ``mode`` is, in words (``a regular file``, ``a directory``, ...)."""
    for test, word in ((stat.S_ISREG, "a regular file"), (stat.S_ISDIR, "a directory"),
                       (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                       (stat.S_ISFIFO, "a FIFO (named pipe)"), (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return word
    return "not a regular file"


def _refuse(path: str | Path, mode: int) -> OSError:
    if stat.S_ISDIR(mode):
        return IsADirectoryError(errno.EISDIR, "is a directory", str(path))
    return OSError(errno.EINVAL, f"it is {kind_of(mode)}, not a regular file", str(path))


def check_regular(path: str | Path) -> os.stat_result:
    """``os.stat(path)`` if it is a regular file (a link to one included), else the
    ``OSError`` that says what it is (``FileNotFoundError`` if there is nothing)."""
    st = os.stat(path)
    if not stat.S_ISREG(st.st_mode):
        raise _refuse(path, st.st_mode)
    return st


def _size(n: int) -> str:
    return f"{n / 2**20:.1f} MiB" if n >= 2**20 else f"{n} bytes"


def read_bytes(path: str | Path, limit: Optional[int] = LIMIT) -> bytes:
    """The bytes of the regular file ``path``, refused (``OSError``, ``EFBIG``) if it holds more
    than ``limit`` bytes (None: no limit but its size). Opened without blocking (a FIFO put
    there after the check is refused, not waited on)."""
    check_regular(path)
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise _refuse(path, st.st_mode)
        if limit is not None and st.st_size > limit:
            raise OSError(errno.EFBIG, f"{_size(st.st_size)}, more than the {_size(limit)} an input file may hold",
                          str(path))
        with os.fdopen(fd, "rb", closefd=False) as f:
            data = f.read(st.st_size + 1 if limit is None else limit + 1)
            if limit is None:  # grown since the fstat: read the rest as it is now
                data += f.read()
    finally:
        os.close(fd)
    if limit is not None and len(data) > limit:
        raise OSError(errno.EFBIG, f"more than the {_size(limit)} an input file may hold", str(path))
    return data


def read_text(path: str | Path, limit: Optional[int] = LIMIT) -> str:
    """``read_bytes`` decoded as UTF-8 (a ``UnicodeDecodeError`` if it is not; for a file over
    the limit, if its first 4 KiB are not: a recording given as a scenario is said to be
    that, not too large)."""
    try:
        return read_bytes(path, limit).decode()
    except OSError as exc:
        if exc.errno == errno.EFBIG:
            with open(path, "rb") as f:
                codecs.getincrementaldecoder("utf-8")().decode(f.read(4096), final=False)
        raise
