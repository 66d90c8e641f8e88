"""Which of the tool's YAML files a document is (scenario, sweep, study, laws), so that a file
given to the wrong command is named as what it is, in one line, instead of a list of every
key the command did not expect."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal, Optional

from ..errors import ScenarioError

FileKind = Literal["scenario", "sweep", "study", "laws"]

# The key that tells each kind apart, checked in this order (a study has a base: as a sweep
# does; a scenario's blocks are mappings as a laws file's are).
_TELLTALE: tuple[tuple[FileKind, tuple[str, ...]], ...] = (
    ("study", ("study", "blocks", "population")),
    ("sweep", ("vary", "base")),
    ("scenario", ("model", "trajectory", "controller", "joints")),
)

_NAMED: dict[FileKind, str] = {
    "scenario": "a scenario file", "sweep": "a sweep file", "study": "a study file", "laws": "a laws file",
}

_HOLDING: dict[FileKind, str] = {
    "scenario": "one run: model, trajectory, controller, ...",
    "sweep": "a base: scenario and what to vary: over it",
    "study": "study:, base: and blocks:",
    "laws": "the laws the studies compare, named by a study's laws: key",
}


def described(kind: FileKind) -> str:
    """``a sweep file (a base: scenario and what to vary: over it)``: the kind and what it holds."""
    return f"{_NAMED[kind]} ({_HOLDING[kind]})"


def is_laws_file(document: Any) -> bool:
    """A laws file (``laws.yaml``): a mapping of law labels to mappings of scenario keys, with
    none of a study's keys."""
    return (isinstance(document, dict) and bool(document) and "study" not in document
            and all(isinstance(v, dict) for v in document.values()))


_COMMAND: dict[FileKind, str] = {
    "scenario": "ppc-mujoco run",
    "sweep": "ppc-mujoco sweep",
    "study": "ppc-mujoco study",
}


def file_kind(document: Any) -> Optional[tuple[FileKind, Optional[str]]]:
    """The kind of a parsed YAML document and the key that tells it (None for a laws file,
    which is told by its shape), or None when it is none of them."""
    if not isinstance(document, dict) or not document:
        return None
    for kind, keys in _TELLTALE:
        for key in keys:
            if key in document:
                return kind, key
    return ("laws", None) if is_laws_file(document) else None


def refuse_other_kind(document: Any, expected: FileKind, *, path: str | Path) -> None:
    """Raise one ``ScenarioError`` line when ``document`` is plainly another kind of file
    than ``expected`` (it has a key that tells another kind and none that tells this one),
    naming the key that tells it and the command it is for."""
    if isinstance(document, dict) and any(key in document for key in dict(_TELLTALE).get(expected, ())):
        return
    found = file_kind(document)
    if found is None or found[0] == expected:
        return
    kind, key = found
    shown = str(path)
    what = f"this is {described(kind)}, not {_NAMED[expected]}"
    command = _COMMAND.get(kind)
    hint = f"; run it with `{command} {shown}`" if command else ""
    if kind == "scenario" and expected == "sweep":
        hint += " or name it as the base: of a sweep"
    raise ScenarioError(what + hint, path=shown, key=key)
