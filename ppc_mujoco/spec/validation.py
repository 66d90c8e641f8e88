"""Building blocks of scenario validation: pydantic errors turned into one uniform line per
problem, and a YAML loader that refuses duplicate keys (the strict number types of the
parameter models are in ``ppc_mujoco.reals``).

Every problem is a ``(key, message)`` pair: ``key`` is the path in the file
(``bounds.Delta[1]``), ``message`` says what was expected and what was found
(``expected a number > 0, got 0.0``).
"""

from __future__ import annotations

import difflib
import re
import typing
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import yaml
from pydantic import BaseModel, ValidationError

from ..errors import ScenarioError

__all__ = [
    "Problem",
    "NAME_PATTERN",
    "key_path",
    "show",
    "suggest",
    "problems_from",
    "string_key_problems",
    "UniqueKeyLoader",
    "parse_yaml",
]

Problem = tuple[str, str]

_PLAIN_KEY = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")

#: A name that becomes a file name: letters, digits, ``_ . -``, not starting with ``.`` or ``-``.
NAME_PATTERN = r"^[A-Za-z0-9_][A-Za-z0-9_.-]*$"


def key_path(loc: Iterable[Any], prefix: str = "") -> str:
    """``("bounds", "Delta", 1)`` → ``bounds.Delta[1]`` (after ``prefix``)."""
    out = prefix
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        elif _PLAIN_KEY.fullmatch(str(part)):
            out += ("." if out else "") + str(part)
        else:  # a key no scenario uses (spaces, dots, control characters): quoted, on one line
            out += f"[{str(part)!r}]"
    return out


def show(value: Any, limit: int = 60) -> str:
    """A bad value as the user wrote it, shortened."""
    if value is None:
        text = "null (no value)"
    elif isinstance(value, bool):
        text = "true" if value else "false"
    elif isinstance(value, dict):
        text = "a mapping {" + ", ".join(k if isinstance(k, str) and _PLAIN_KEY.fullmatch(k) else repr(k) for k in value) + "}"
    else:
        text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def suggest(bad: str, valid: Iterable[str]) -> str:
    """``; did you mean 'x'?`` for the nearest valid name, or nothing."""
    near = difflib.get_close_matches(str(bad), list(valid), n=1, cutoff=0.6)
    return f"; did you mean {near[0]!r}?" if near else ""


def _plural(n: int, word: str = "value") -> str:
    return f"{n} {word}" + ("" if n == 1 else "s")


#: pydantic's errors of a number out of bounds: their words and the bound's key in ``ctx``.
_BOUND = {"greater_than": ("a number >", "gt"), "greater_than_equal": ("a number >=", "ge"),
          "less_than": ("a number <", "lt"), "less_than_equal": ("a number <=", "le")}
#: pydantic's errors of a list too short or too long: their words and the length's key in ``ctx``.
_LENGTH = {"too_short": ("at least", "min_length"), "too_long": ("at most", "max_length")}


def _expected(item: Mapping[str, Any]) -> str | None:
    """What pydantic's error ``item`` expected, in words; ``None`` if it has no such phrase."""
    kind, ctx = item["type"], item.get("ctx") or {}
    simple = {
        "float_type": "a number",
        "float_parsing": "a number",
        "finite_number": "a finite number",
        "int_type": "an integer",
        "int_parsing": "an integer",
        "int_from_float": "an integer",
        "string_type": "a string",
        "bool_type": "true or false",
        "bool_parsing": "true or false",
        "list_type": "a list",
        "tuple_type": "a list",
        "set_type": "a list",
        "dict_type": "a mapping of keys",
        "model_type": "a mapping of keys",
        "model_attributes_type": "a mapping of keys",
    }
    if kind in simple:
        return simple[kind]
    if kind in _BOUND:
        words, bound = _BOUND[kind]
        return f"{words} {ctx[bound]:g}"
    if kind in _LENGTH:
        words, length = _LENGTH[kind]
        return f"{words} {_plural(ctx[length])}"
    if kind == "literal_error":
        return f"one of {ctx['expected']}"
    if kind == "string_pattern_mismatch":
        if ctx["pattern"] == NAME_PATTERN:
            return "a name made of letters, digits, '_', '.' and '-' (it names the output files)"
        return f"a string matching {ctx['pattern']}"
    return None


def _choices(item: Mapping[str, Any]) -> list[str]:
    """The allowed values of a ``literal_error`` (pydantic gives them as ``'a', 'b' or 'c'``)."""
    text = str((item.get("ctx") or {}).get("expected", ""))
    return [v.strip().strip("'") for v in text.replace(" or ", ", ").split(", ") if v.strip()]


def _model_at(model: type[BaseModel], loc: tuple[Any, ...]) -> type[BaseModel] | None:
    """The pydantic model whose keys sit at ``loc`` inside ``model`` (``None`` if not a model)."""
    for part in loc:
        if isinstance(part, int):
            continue
        info = model.model_fields.get(part)
        if info is None:
            return None
        candidates = [info.annotation, *typing.get_args(info.annotation)]
        found = [c for c in candidates if isinstance(c, type) and issubclass(c, BaseModel)]
        if not found:
            return None
        model = found[0]
    return model


def problems_from(err: ValidationError, model: type[BaseModel], prefix: str = "", extra: Iterable[str] = ()) -> list[Problem]:
    """One ``(key, message)`` per pydantic error raised by validating ``model``; an unknown
    key gets the nearest valid one as a suggestion (and the "missing" line for that valid
    key, the same typo, is dropped). ``extra`` are keys accepted at the top besides the
    model's fields (``name`` of a controller block)."""
    out: list[Problem] = []
    typos: set[str] = set()
    for item in err.errors():
        loc = tuple(p for p in item["loc"] if not (isinstance(p, str) and p.startswith("function-")))
        kind = item["type"]
        value = item.get("input")
        if kind == "extra_forbidden":
            inner = _model_at(model, loc[:-1])
            fields = ([*extra] if not loc[:-1] else []) + (list(inner.model_fields) if inner else [])
            hint = suggest(str(loc[-1]), fields)
            if hint:
                typos.add(key_path((*loc[:-1], difflib.get_close_matches(str(loc[-1]), fields, n=1, cutoff=0.6)[0]), prefix))
            out.append((key_path(loc, prefix), f"unknown key{hint} (valid here: {', '.join(fields)})"))
            continue
        if kind == "invalid_key":
            out.append((key_path(loc[:-1], prefix) or "(top level)", f"keys must be strings, got {show(value)}"))
            continue
        key = key_path(loc, prefix) or prefix or "(top level)"
        if kind == "missing":
            if loc and isinstance(loc[-1], int):  # a fixed-length list that is too short
                out.append((key_path(loc[:-1], prefix), f"expected more values, got {show(value)}"))
            else:
                out.append((key, "required key is missing"))
            continue
        expected = _expected(item)
        if expected is not None:
            hint = suggest(value, _choices(item)) if kind == "literal_error" and isinstance(value, str) else ""
            out.append((key, f"expected {expected}, got {show(value)}{hint}"))
        else:  # our own validators: the message already names what was expected
            msg = item["msg"].removeprefix("Value error, ").removeprefix("Assertion failed, ")
            out.append((key, msg))
    return [(k, m) for k, m in out if not (k in typos and m == "required key is missing")]


def string_key_problems(data: Any, loc: tuple = ()) -> list[Problem]:
    """Mapping keys that are not strings (YAML allows ``1:`` or ``true:``), anywhere in ``data``."""
    out: list[Problem] = []
    if isinstance(data, dict):
        for k, v in data.items():
            if not isinstance(k, str):
                out.append((key_path(loc) or "(top level)", f"keys must be strings, got {show(k)}"))
            else:
                out += string_key_problems(v, (*loc, k))
    elif isinstance(data, list):
        for i, v in enumerate(data):
            out += string_key_problems(v, (*loc, i))
    return out


class UniqueKeyLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that refuses a key given twice in one mapping (PyYAML would
    silently keep the last one) and every alias (``*name``: a file of a few lines could
    otherwise expand to billions of values, "billion laughs"), and reads ``1e7``,
    ``1.0e7``, ``2E-3`` as numbers (YAML 1.2; PyYAML's YAML 1.1 wants a dot and a signed
    exponent, ``1.0e+7``, and would give the string ``'1e7'``)."""

    def compose_node(self, parent, index):
        if self.check_event(yaml.events.AliasEvent):
            event = self.peek_event()
            raise yaml.composer.ComposerError(
                None, None, f"an alias (*{event.anchor}) is not accepted here: write the value out", event.start_mark)
        return super().compose_node(parent, index)

    def construct_mapping(self, node, deep=False):
        seen: dict[Any, Any] = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            try:
                hash(key)
            except TypeError:
                raise yaml.constructor.ConstructorError(
                    "while constructing a mapping", node.start_mark, "found an unhashable key", key_node.start_mark
                ) from None
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    f"key {key!r} first given on line {seen[key].line + 1}", seen[key],
                    f"duplicate key {key!r}", key_node.start_mark,
                )
            seen[key] = key_node.start_mark
        return super().construct_mapping(node, deep=deep)


UniqueKeyLoader.yaml_implicit_resolvers = {k: list(v) for k, v in yaml.SafeLoader.yaml_implicit_resolvers.items()}
UniqueKeyLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."))


def parse_yaml(text: str, *, path: str | Path) -> Any:
    """The YAML document ``text`` (duplicate keys refused), for every file the package reads
    (scenario, sweep, study); a syntax error is one ``ScenarioError`` line naming ``path``
    and where it is (``YAML syntax error: line 4, column 17: expected ',' or ']' ...``)."""
    try:
        return yaml.load(text, Loader=UniqueKeyLoader)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark is not None else ""
        context = f" ({exc.context})" if exc.context and exc.problem_mark is not None else ""
        raise ScenarioError(f"YAML syntax error: {where}{exc.problem}{context}", path=str(path)) from None
    except (yaml.YAMLError, ValueError, TypeError, RecursionError) as exc:  # e.g. a timestamp out of range
        raise ScenarioError(f"YAML error: {' '.join(str(exc).split())}", path=str(path)) from None
