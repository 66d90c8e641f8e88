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

__all__ = ["load_document", "set_key", "variant", "variant_text"]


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


def set_key(doc: dict, key: str, value: Any) -> None:
    """``doc[a][b][c] = value`` for ``key = "a.b.c"``, creating mappings on the way;
    ``value = None`` removes the key."""
    parts = key.split(".")
    node = doc
    for p in parts[:-1]:
        node = node.setdefault(p, {})
        if not isinstance(node, dict):
            raise ScenarioError(f"cannot set {key!r}: {p!r} is not a mapping", key=key)
    if value is None:
        node.pop(parts[-1], None)
    else:
        node[parts[-1]] = _plain(value)


def variant_text(base: str | Path, overrides: Mapping[str, Any], *, name: Optional[str] = None) -> str:
    """The YAML text of a variant (for writing a scenario file of it)."""
    doc = copy.deepcopy(load_document(base))
    for k, v in overrides.items():
        set_key(doc, k, v)
    if name is not None:
        doc["name"] = name
    return yaml.safe_dump(doc, sort_keys=False)


def variant(base: str | Path, overrides: Mapping[str, Any] = {}, *, name: Optional[str] = None) -> Scenario:
    """The scenario ``base`` with ``overrides`` applied, validated; paths stay relative to ``base``."""
    text = variant_text(base, overrides, name=name)
    return parse_scenario(yaml.safe_load(text), path=Path(base), text=text)
