"""Write ``docs/api.md``, the reference of the Python API, from the docstrings.

    python docs/make_api_reference.py          # rewrite docs/api.md
    python docs/make_api_reference.py --check  # exit 1 if docs/api.md is not what the docstrings give

Documents every name the package exports (``ppc_mujoco.__all__``: the functions, the result
and recording types, the errors), the types they return without exporting them
(``ResolvedScenario``, ``Result.scenario``) and the two ways to add a controller
(``Controller``, ``GainLaw``): each one's signature as written in the source and its
docstring, and for a class its public methods and properties (its own and those of its
bases in the package). Standard library only (``inspect``); ``tests/test_docs.py`` checks
that the committed file is up to date.
"""

from __future__ import annotations

import argparse
import inspect
import sys
from pathlib import Path

import ppc_mujoco
from ppc_mujoco.kernels import Controller
from ppc_mujoco.kernels.gain_law import GainLaw
from ppc_mujoco.simulation.prepare import ResolvedScenario
from ppc_mujoco.spec.scenario import ScenarioKeys

OUT = Path(__file__).resolve().parent / "api.md"
#: Types the API hands back without exporting them (``Result.scenario``), and their base.
RETURNED = {"ppc_mujoco.simulation.prepare.ResolvedScenario": ResolvedScenario, "ppc_mujoco.spec.scenario.ScenarioKeys": ScenarioKeys}
EXTENSIONS = {"ppc_mujoco.kernels.Controller": Controller, "ppc_mujoco.kernels.gain_law.GainLaw": GainLaw}

HEADER = """\
# Python API reference

Generated from the docstrings by `python docs/make_api_reference.py` (do not edit by hand;
`tests/test_docs.py` fails when it is out of date). A tour with examples:
[cli.md](cli.md), *Python API*. Back to the [README](../README.md).
"""


def _parameter(p: inspect.Parameter) -> str:
    text = p.name
    if p.kind is p.VAR_POSITIONAL:
        text = "*" + text
    elif p.kind is p.VAR_KEYWORD:
        text = "**" + text
    if p.annotation is not p.empty:
        text += f": {p.annotation if isinstance(p.annotation, str) else inspect.formatannotation(p.annotation)}"
    if p.default is not p.empty:
        text += f" = {p.default!r}" if p.annotation is not p.empty else f"={p.default!r}"
    return text


def signature(obj) -> str:
    """``(a: int, *, b: str = 'x') -> Result``, from the annotations as written in the source."""
    try:
        sig = inspect.signature(obj)
    except (TypeError, ValueError):
        return "(...)"
    parts: list[str] = []
    star = False
    for p in sig.parameters.values():
        if p.kind is p.KEYWORD_ONLY and not star:
            parts.append("*")
            star = True
        star = star or p.kind is p.VAR_POSITIONAL
        parts.append(_parameter(p))
    ret = sig.return_annotation
    shown = "" if ret is sig.empty else f" -> {ret if isinstance(ret, str) else inspect.formatannotation(ret)}"
    return f"({', '.join(parts)}){shown}"


def _doc(obj) -> str:
    return (inspect.getdoc(obj) or "(no docstring)").strip()


def _members(cls: type) -> list[str]:
    """The public methods and properties of ``cls`` and of its bases in this package (a
    ``Scenario`` has those of ``ScenarioKeys``), each once, the class's own first."""
    out = []
    seen: set[str] = set()
    own = [c for c in cls.__mro__ if c.__module__.startswith("ppc_mujoco")] or [cls]
    for name, value in ((n, v) for c in own for n, v in c.__dict__.items()):
        if name.startswith("_") or name in seen:
            continue
        seen.add(name)
        if isinstance(value, property):
            out.append(f"* `{name}` (property): {_doc(value)}" if value.__doc__ else f"* `{name}` (property)")
        elif isinstance(value, (classmethod, staticmethod)) or inspect.isfunction(value):
            func = value.__func__ if isinstance(value, (classmethod, staticmethod)) else value
            if getattr(func, "__doc__", None):
                out.append(f"* `{name}{signature(func)}`: {_doc(func)}")
            else:
                out.append(f"* `{name}{signature(func)}`")
    return [line.replace("\n", "\n  ") for line in out]


def entry(qualified: str, obj) -> str:
    kind = "class" if inspect.isclass(obj) else "function"
    sig = "" if inspect.isclass(obj) and issubclass(obj, BaseException) else signature(obj)
    lines = [f"### `{qualified}`", "", f"{kind} `{obj.__name__}{sig}`, defined in `{obj.__module__}`", "", _doc(obj)]
    if inspect.isclass(obj):
        members = _members(obj)
        if members:
            lines += ["", *members]
    return "\n".join(lines) + "\n"


def render() -> str:
    names = [n for n in ppc_mujoco.__all__ if not n.startswith("__")]
    parts = [HEADER, "## `ppc_mujoco`\n", _doc(ppc_mujoco) + "\n"]
    parts += [entry(f"ppc_mujoco.{n}", getattr(ppc_mujoco, n)) for n in names]
    parts += ["## Types the API returns\n", "Not exported, reached through the results (``Result.scenario``).\n"]
    parts += [entry(q, obj) for q, obj in RETURNED.items()]
    parts += ["## Adding a controller\n", "The two base classes ([developing.md](developing.md), *Adding a controller*).\n"]
    parts += [entry(q, obj) for q, obj in EXTENSIONS.items()]
    return "\n".join(parts)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Write docs/api.md from the docstrings.")
    parser.add_argument("--check", action="store_true", help="exit 1 if docs/api.md is out of date, write nothing")
    args = parser.parse_args(argv)
    text = render()
    if args.check:
        if not OUT.exists() or OUT.read_text() != text:
            print(f"{OUT} is out of date: run python docs/make_api_reference.py", file=sys.stderr)
            return 1
        return 0
    OUT.write_text(text)
    print(f"wrote {OUT}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
