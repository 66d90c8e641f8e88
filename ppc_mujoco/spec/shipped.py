"""The files that ship with the package: scenarios, their studies and sweeps, and the MJCF models.

In a checkout they are the repository's top-level folders ``scenarios/`` (with
``studies/`` and ``sweeps/``) and ``models/``; the wheel carries the same folders as
``ppc_mujoco/data/scenarios`` and ``ppc_mujoco/data/models`` (mapped there by the build
configuration, ``[tool.setuptools.package-dir]`` in ``pyproject.toml``), so the relative
paths inside the files (``model: ../models/two_link.xml``, ``base: ../paper.yaml``) hold
in both.

A file is named either by a path (used as it is) or by a bare name (``paper``,
``phi_hat0``, ``baseline``): ``find(name, kind)`` looks in ``./scenarios/`` of the working
directory first (copies made by ``ppc-mujoco init`` and edited there), then in the shipped
files.
"""

from __future__ import annotations

import importlib.metadata
import re
import shutil
from pathlib import Path
from typing import Optional

from ..errors import ScenarioError

__all__ = ["KINDS", "LAWS_FILE", "ARMS_EXTRA", "extra_packages", "data_root", "find", "looks_like_name", "names", "study_names", "copy_out"]

#: Where each kind of file lives under ``scenarios/``.
KINDS: dict[str, str] = {"scenario": "", "study": "studies", "sweep": "sweeps"}
#: A file of the studies' folder that is not a study.
LAWS_FILE = "laws"
#: The optional dependencies that install the robot packages whose arms the shipped scenarios
#: name by ``model: package:NAME/...`` (``pip install 'ppc-mujoco[arms]'``).
ARMS_EXTRA = "arms"

_PACKAGE = Path(__file__).resolve().parent.parent


def extra_packages(extra: str) -> frozenset[str]:
    """The import names (``dm_control`` for ``dm-control``) of the packages that the installed
    ppc-mujoco's optional dependencies ``extra`` list; empty when its metadata is not found."""
    try:
        requires = importlib.metadata.requires("ppc-mujoco") or []
    except importlib.metadata.PackageNotFoundError:
        return frozenset()
    marker = re.compile(r"extra\s*==\s*['\"]" + re.escape(extra) + r"['\"]")
    return frozenset(re.split(r"[\s\[<>=!~;(]", r, maxsplit=1)[0].lower().replace("-", "_")
                     for r in requires if marker.search(r))


def data_root() -> Path:
    """The folder holding ``scenarios/`` and ``models/``: ``ppc_mujoco/data`` of an installed
    wheel, else the repository's root (a checkout)."""
    for root in (_PACKAGE / "data", _PACKAGE.parent):
        if (root / "scenarios").is_dir() and (root / "models").is_dir():
            return root
    raise ScenarioError(f"the shipped scenarios and models are missing (looked in {_PACKAGE / 'data'} and {_PACKAGE.parent}): "
                        "reinstall ppc-mujoco")


def _folder(root: Path, kind: str) -> Path:
    sub = KINDS[kind]
    return root / "scenarios" / sub if sub else root / "scenarios"


def names(kind: str = "scenario") -> list[str]:
    """The shipped files of a kind, by name (``paper``, ``funnel``, ...)."""
    folder = _folder(data_root(), kind)
    return sorted(p.stem for p in folder.glob("*.yaml"))


def study_names() -> list[str]:
    """The shipped studies, by name (the studies' folder less its laws file)."""
    return [n for n in names("study") if n != LAWS_FILE]


def looks_like_name(text: str | Path) -> bool:
    """A bare name (no folder, no suffix) rather than a path."""
    s = str(text)
    return bool(s) and "/" not in s and "\\" not in s and not Path(s).suffix


def _named(name: str, kind: str, cwd: Optional[Path]) -> tuple[Path, Path]:
    """Where a bare ``name`` is looked for, in order: ``./scenarios/[sub/]NAME.yaml`` (under
    ``cwd``, default the working directory), then the shipped one."""
    return (_folder(Path.cwd() if cwd is None else cwd, kind) / f"{name}.yaml",
            _folder(data_root(), kind) / f"{name}.yaml")


def find(name_or_path: str | Path, kind: str = "scenario", *, cwd: Optional[Path] = None) -> Path:
    """The file ``name_or_path`` names: a path as it is (if it exists, or is not a bare name),
    else ``./scenarios/[sub/]NAME.yaml`` if there is one, else the shipped one.

    Raises ``ScenarioError`` listing the shipped names when a bare name is found nowhere, and
    one naming the right path or name when a file name (``paper.yaml``) is given from the
    folder above ``scenarios/``, or a missing path (``scenarios/paper.yaml`` from another
    folder) ends in the name of a shipped file."""
    path = Path(name_or_path)
    if path.exists():
        return path
    if looks_like_name(name_or_path):
        found = next((p for p in _named(path.name, kind, cwd) if p.is_file()), None)
        if found is not None:
            return found
        shown = study_names() if kind == "study" else names(kind)  # the laws file is not a study
        raise ScenarioError(f"no such file, and no shipped {kind} of that name (shipped: {', '.join(shown)})",
                            path=str(name_or_path))
    if path.suffix == ".yaml" and looks_like_name(path.stem):  # paper.yaml from the root, scenarios/paper.yaml from elsewhere
        here, shipped = _named(path.stem, kind, cwd)
        where = [str(_folder(Path(), kind) / path.name)] if here.is_file() and path.parent == Path(".") else []
        if shipped.is_file():
            where.append(f"the shipped {kind} '{path.stem}'")
        if where:
            raise ScenarioError(f"no such file (did you mean {' or '.join(where)}?)", path=str(name_or_path))
    return path


def copy_out(target: Path, *, force: bool = False) -> list[Path]:
    """Copy the shipped ``scenarios/`` (with studies and sweeps) and ``models/`` into
    ``target``, to edit; an existing file is kept unless ``force``. Returns the files written."""
    root = data_root()
    target = Path(target)
    if target.exists() and not target.is_dir():
        raise ScenarioError("not a folder (init copies the shipped scenarios and models into a folder)", path=str(target))
    todo = []
    for folder in ("scenarios", "models"):
        for src in sorted((root / folder).rglob("*")):
            if src.is_file() and src.suffix in (".yaml", ".json", ".xml") and "__pycache__" not in src.parts:
                todo.append((src, target / src.relative_to(root)))
    clash = [dst for _, dst in todo if dst.exists()]
    if clash and not force:
        raise ScenarioError(f"{len(clash)} file(s) already there, e.g. {clash[0]}; nothing copied (--force overwrites them)",
                            path=str(target))
    written = []
    for src, dst in todo:
        dst.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(src, dst)
        written.append(dst)
    return written
