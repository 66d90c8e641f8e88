"""The package's exceptions: one root, specific subclasses that also derive from the
matching builtin, so callers can catch either."""

from __future__ import annotations


class PpcError(Exception):
    """Root of every error this package raises on purpose."""


class ScenarioError(PpcError, ValueError):
    """A scenario file is malformed: the message names the file and the key."""

    def __init__(self, message: str, *, path: str | None = None, key: str | None = None):
        self.path = path
        self.key = key
        where = ""
        if path is not None:
            where = f"{path}: "
        if key:
            where += f"{key}: "
        super().__init__(f"{where}{message}")


class ModelError(PpcError, ValueError):
    """An MJCF model cannot be used for the scenario (missing site, joint count, ...)."""


class RecordingError(PpcError, OSError):
    """A recording cannot be read or written."""


class RegistryError(PpcError, KeyError):
    """An unknown name was looked up in a registry (controller, trajectory, kinematics)."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


class ControllerFault(PpcError, ArithmeticError):
    """The controller cannot produce a finite command (e.g. ``Ĵ`` singular).

    Raised during a run; the engine records it as an event and stops the run.
    """

    def __init__(self, kind: str, message: str):
        self.kind = kind
        super().__init__(message)
