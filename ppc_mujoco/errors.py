"""The package's exceptions: one root, specific subclasses that also derive from the
matching builtin, so callers can catch either."""

from __future__ import annotations

from collections.abc import Sequence


class PpcError(Exception):
    """Root of every error this package raises on purpose."""


class ScenarioError(PpcError, ValueError):
    """A scenario file is malformed: the message names the file and the key.

    One error may carry several problems (``problems``: ``[(key, message)]``, the first
    being ``key``/``message``); ``str()`` gives one line per problem,
    ``FILE: KEY: MESSAGE``.
    """

    def __init__(
        self,
        message: str,
        *,
        path: str | None = None,
        key: str | None = None,
        more: Sequence[tuple[str, str]] = (),
    ):
        self.path = path
        self.key = key
        self.message = message
        self.problems: list[tuple[str | None, str]] = [(key, message), *more]
        super().__init__("\n".join(self._line(k, m) for k, m in self.problems))

    def _line(self, key: str | None, message: str) -> str:
        where = f"{self.path}: " if self.path is not None else ""
        if key:
            where += f"{key}: "
        return f"{where}{message}"


class ModelError(PpcError, ValueError):
    """An MJCF model cannot be used for the scenario (missing site, joint count, ...)."""


class RecordingError(PpcError, OSError):
    """A recording cannot be read or written."""


class ViewerError(PpcError, RuntimeError):
    """The Rerun viewer cannot be opened or served (no display, a port taken, the server failed)."""


class WriteError(PpcError, OSError):
    """An output could not be written (disk full, file too large, no permission, its folder
    removed): ``path`` the file meant, ``cause`` why (the system's words), ``note`` what became
    of the unfinished files. ``str()`` is one line: ``cannot write PATH: CAUSE; NOTE``."""

    def __init__(self, path: object, cause: str, note: str = ""):
        self.path = str(path)
        self.cause = cause
        self.note = note
        super().__init__(f"cannot write {self.path}: {cause}" + (f"; {note}" if note else ""))

    def noted(self, note: str) -> WriteError:
        """The same error with ``note`` (what the caller did about it) added."""
        return WriteError(self.path, self.cause, "; ".join(n for n in (self.note, note) if n))


class ResourceError(PpcError, MemoryError):
    """The machine, not the input, refused: memory or address space ran out (MuJoCo could not
    allocate, a library could not be mapped). The command line says which resource in one
    line and exits 3 (``cli.EXIT_RUN_FAILED``), not 2."""


class RegistryError(PpcError, KeyError):
    """An unknown name was looked up in a registry (controller, trajectory, kinematics)."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""
