"""Variants of a scenario file: the same YAML document with some keys replaced.

A variant goes through the same validation as a file (``parse_scenario``), so an
override that is wrong is reported with the base file and the key. Keys are dotted
paths into the document: ``control_period``, ``physics.kv``, ``sensing.camera.noise``,
``controller.phi_hat0``. Studies, baselines and tests build their runs this way.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Optional

import numpy as np
import yaml

from ..errors import ScenarioError
from .scenario import Scenario, parse_scenario

__all__ = ["load_document", "set_key", "variant", "variant_text", "blame_overrides"]


def load_document(path: str | Path) -> dict:
    """The scenario file as a plain mapping."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ScenarioError(f"cannot read: {exc}", path=str(path)) from None
    if not isinstance(data, dict):
        raise ScenarioError("a scenario must be a mapping of keys", path=str(path))
    return data


def _plain(value: Any) -> Any:
    """NumPy scalars and arrays to the plain Python values YAML writes."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    return value


def set_key(doc: dict, key: str, value: Any, *, broadcast: bool = False) -> None:
    """``doc[a][b][c] = value`` for ``key = "a.b.c"``, creating mappings on the way (the one
    setter of dotted keys: variants, overrides, studies, sweeps); ``value = None`` removes the
    key. ``broadcast``: a single value given for a list gives every component that value (a
    sweep's ``controller.k: 2.0`` for ``k: [1.0, 1.0]``; a number only: ``q0: home`` names a
    keyframe). ``ScenarioError`` (with ``key``) when a part of the path is not a mapping."""
    parts = key.split(".")
    node = doc
    for p in parts[:-1]:
        node = node.setdefault(p, {})
        if not isinstance(node, dict):
            raise ScenarioError(f"cannot set {key!r}: {p!r} is not a mapping", key=key)
    if value is None:
        node.pop(parts[-1], None)
        return
    value = _plain(value)
    base = node.get(parts[-1])
    if broadcast and isinstance(base, list) and isinstance(value, (int, float)):  # a name (q0: home) is not broadcast
        value = [value] * len(base)
    node[parts[-1]] = value


def variant_text(base: str | Path, overrides: Mapping[str, Any], *, name: Optional[str] = None) -> str:
    """The YAML text of a variant (for writing a scenario file of it)."""
    doc = copy.deepcopy(load_document(base))
    for k, v in overrides.items():
        set_key(doc, k, v)
    if name is not None:
        doc["name"] = name
    return yaml.safe_dump(doc, sort_keys=False)


def _from_override(key: Optional[str], overrides: Mapping[str, Any]) -> Optional[str]:
    """The override that a problem at ``key`` comes from (None: the base file's own)."""
    if not key:
        return None
    for o in overrides:
        if key == o or key.startswith((o + ".", o + "[")) or o.startswith(key + "."):
            return o
    return None


def blame_overrides(exc: ScenarioError, overrides: Mapping[str, Any], base: str | Path) -> ScenarioError:
    """``exc`` (raised for a variant of ``base``) with each problem an override caused said to
    be the override's: ``paper.yaml, overrides: controller.Gama: unknown key ... (the override
    'controller.Gama', not paper.yaml)``; the base file's own problems are left as they are."""
    name = Path(base).name
    problems = []
    blamed = 0
    for key, msg in exc.problems:
        o = _from_override(key, overrides)
        if o is not None:
            blamed += 1
            msg = f"{msg} (the override {o!r} = {_plain(overrides[o])!r}, not {name})"
        problems.append((key, msg))
    if not blamed:
        return exc
    path = f"{exc.path}, overrides" if exc.path and blamed == len(problems) else exc.path
    (key, msg), *more = problems
    return ScenarioError(msg, path=path, key=key, more=[(k or "", m) for k, m in more])


def variant(base: str | Path, overrides: Mapping[str, Any] = {}, *, name: Optional[str] = None) -> Scenario:
    """The scenario ``base`` with ``overrides`` applied, validated; paths stay relative to ``base``.
    A problem an override causes is reported as the override's (``blame_overrides``)."""
    text = variant_text(base, overrides, name=name)
    try:
        return parse_scenario(yaml.safe_load(text), path=Path(base), text=text)
    except ScenarioError as exc:
        raise blame_overrides(exc, overrides, base) from None
