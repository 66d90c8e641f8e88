"""The files a model needs to compile, beside its top-level MJCF: the files it includes
(``<include file=...>``, followed recursively) and the files its assets load (meshes,
textures and the six faces of a cube texture, height fields, skins), found through
``MjSpec`` (which knows ``meshdir``/``texturedir`` after the includes are read).

Each file is named by its path relative to the *root*, the deepest folder that holds the
MJCF and every one of these files, so that writing them back under any folder at those
paths (``write_tree``) rebuilds a tree the MJCF compiles from, unmodified. A model of one
file has no others and its root is its own folder: its name is its file name.
"""

from __future__ import annotations

import hashlib
import os
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path, PurePosixPath

import mujoco

from ..errors import ModelError

__all__ = ["ModelFile", "ModelFiles", "model_files", "relocate", "write_tree", "store_by_hash", "sha256", "ATTACH_LIMIT", "STORE_DIR"]

#: Above this many bytes of other files, a recording does not attach them: they are stored
#: once, named by their hash, in ``STORE_DIR`` beside the recording, and referenced by hash.
ATTACH_LIMIT = 16 * 2**20
#: The folder beside a recording that holds the files of the models over ``ATTACH_LIMIT``.
STORE_DIR = "model-files"


def sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


@dataclass(frozen=True)
class ModelFile:
    """One file of a model: ``path`` relative to the root (POSIX), its bytes and their hash."""

    path: str
    data: bytes

    @property
    def sha256(self) -> str:
        return sha256(self.data)

    @property
    def size(self) -> int:
        return len(self.data)


@dataclass(frozen=True)
class ModelFiles:
    """The top-level MJCF (``main``, its path relative to the root) and the other files."""

    main: str
    others: tuple[ModelFile, ...]
    #: The root's absolute path where the model was read (``relocate`` points a model's
    #: absolute references into it at the folder the files are written back to).
    root: str = ""

    @property
    def size(self) -> int:
        """Bytes of the other files."""
        return sum(f.size for f in self.others)

    @property
    def by_hash(self) -> bool:
        """The other files are over ``ATTACH_LIMIT``: a recording references them by hash."""
        return self.size > ATTACH_LIMIT

    @property
    def note(self) -> str:
        """What a recording does with the other files (a sentence of the run's notes)."""
        size = f"{self.size / 1e6:.3g} MB" if self.size >= 1e5 else f"{self.size / 1e3:.3g} kB"
        where = (f"over {ATTACH_LIMIT >> 20} MiB: stored once by their SHA-256 in {STORE_DIR}/ beside the recording, "
                 "which references them by hash" if self.by_hash else "attached to the recording with their paths and SHA-256")
        return f"model files: {self.main} needs {len(self.others)} other file{'s' if len(self.others) != 1 else ''} ({size}), {where}"


def _includes(path: Path, top_dir: Path, seen: set[Path]) -> list[Path]:
    """Files included by ``path`` (recursively): an include's file is relative to the main
    file's folder (MuJoCo's rule), or to the including file's when only that exists."""
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError):
        return []  # the compiler names what is wrong with it
    out: list[Path] = []
    for el in root.iter("include"):
        name = el.get("file")
        if not name:
            continue
        cand = [Path(name)] if Path(name).is_absolute() else [top_dir / name, path.parent / name]
        found = next((c for c in cand if c.is_file()), None)
        if found is None or found.resolve() in seen:
            continue
        seen.add(found.resolve())
        out.append(found)
        out += _includes(found, top_dir, seen)
    return out


def _asset_paths(spec: mujoco.MjSpec, top_dir: Path) -> list[Path]:
    """The files the spec's assets load, resolved as the compiler does: relative to
    ``meshdir`` (meshes, height fields, skins) or ``texturedir`` (textures), themselves
    relative to the model's folder."""
    def resolve(folder: str, name: str) -> Path:
        p = Path(name)
        if p.is_absolute():
            return p
        d = Path(folder) if folder else Path()
        return (d if d.is_absolute() else top_dir / d) / p

    out = []
    meshdir, texdir = spec.meshdir or "", spec.texturedir or ""
    for m in spec.meshes:
        if m.file:
            out.append(resolve(meshdir, m.file))
    for h in spec.hfields:
        if h.file:
            out.append(resolve(meshdir, h.file))
    for s in spec.skins:
        if s.file:
            out.append(resolve(meshdir, s.file))
    for t in spec.textures:
        for name in [t.file, *list(t.cubefiles)]:
            if name:
                out.append(resolve(texdir, name))
    return out


def model_files(path: str | Path) -> ModelFiles:
    """The MJCF ``path`` and every file it needs (see the module). Raises ``ModelError``
    when a file the model names cannot be read."""
    path = Path(path)
    top_dir = path.parent
    includes = _includes(path, top_dir, {path.resolve()})
    try:
        spec = mujoco.MjSpec.from_file(str(path))
    except ValueError as exc:
        raise ModelError(f"MJCF {path} does not parse: {' '.join(str(exc).split())}") from None
    files: dict[Path, Path] = {}
    for p in includes + _asset_paths(spec, top_dir):
        files.setdefault(Path(os.path.abspath(p)), p)
    main = Path(os.path.abspath(path))
    root = Path(os.path.commonpath([main.parent, *[p.parent for p in files]]))
    others = []
    for absolute in sorted(files):
        try:
            data = absolute.read_bytes()
        except OSError as exc:
            raise ModelError(f"cannot read {absolute}, a file of {path.name}: {exc.strerror or exc}") from None
        others.append(ModelFile(PurePosixPath(absolute.relative_to(root)).as_posix(), data))
    return ModelFiles(PurePosixPath(main.relative_to(root)).as_posix(), tuple(others), root.as_posix())


def relocate(files: dict[str, bytes], root: str, folder: Path) -> dict[str, bytes]:
    """``files`` (relative path -> bytes) as they are written back under ``folder``: in the
    MJCF files (``.xml``), a path that names a file under the recorded ``root`` absolutely
    (``<include file="/home/me/robot/parts.xml">``, ``meshdir="/home/me/robot/meshes"``) names
    the same file under ``folder`` instead. Other files, and models without absolute paths into
    the root, are returned as they are."""
    root = root.rstrip("/")
    if not root.startswith("/") or root == str(folder):
        return files
    out = {}
    for name, data in files.items():
        if name.lower().endswith(".xml"):
            try:
                text = data.decode("utf-8")
            except UnicodeDecodeError:
                out[name] = data
                continue
            text = re.sub(r'(=\s*["\'])' + re.escape(root) + r'(?=[/"\'])', lambda m: m.group(1) + str(folder), text)
            out[name] = text.encode("utf-8")
        else:
            out[name] = data
    return out


def write_tree(folder: Path, files: dict[str, bytes]) -> None:
    """Write ``files`` (relative POSIX path -> bytes) under ``folder``; a path that would
    leave it (absolute, or with ``..``) raises ``ModelError``."""
    folder = Path(folder)
    for name, data in files.items():
        rel = PurePosixPath(name)
        if rel.is_absolute() or ".." in rel.parts or not rel.parts:
            raise ModelError(f"model file {name!r} is not a path inside the model's folder")
        target = folder.joinpath(*rel.parts)
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes(data)


def store_by_hash(folder: Path, files: ModelFiles) -> Path:
    """Store the other files of ``files`` in ``folder/STORE_DIR``, each named by its SHA-256
    (a file already there is the same bytes and is left alone; a new one is written under a
    temporary name and renamed, so concurrent runs never see half a file). Returns the store."""
    store = Path(folder) / STORE_DIR
    store.mkdir(parents=True, exist_ok=True)
    for f in files.others:
        target = store / f.sha256
        if target.is_file():
            continue
        tmp = store / f".{f.sha256}.{os.getpid()}.tmp"
        tmp.write_bytes(f.data)
        os.replace(tmp, target)
    return store
