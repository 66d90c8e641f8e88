"""Property tests of the scenario loader: generated valid scenarios load, generated
invalid ones raise ``ScenarioError`` (a ``PpcError``), and no input whatever makes the
loader raise anything else."""

import copy
import math

import numpy as np
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ppc_mujoco.errors import PpcError, ScenarioError
from ppc_mujoco.spec.scenario import Scenario, control_steps, loads_scenario, parse_scenario

from .conftest import ROOT

SETTINGS = settings(max_examples=int(__import__("os").environ.get("HYP_N", 150)), deadline=None, suppress_health_check=[HealthCheck.too_slow])

finite = st.floats(min_value=-10, max_value=10, allow_nan=False, allow_infinity=False)
positive = st.floats(min_value=1e-3, max_value=100, allow_nan=False, allow_infinity=False)
pair = lambda s: st.lists(s, min_size=2, max_size=2)  # noqa: E731


@st.composite
def trajectories(draw):
    kind = draw(st.sampled_from(["paper_circle", "circle", "point"]))
    if kind == "point":
        return {"name": "point", "position": draw(pair(finite))}
    block = {"name": kind, "center": draw(pair(finite)), "radius": draw(positive), "omega": draw(finite)}
    if kind == "paper_circle":
        block["rate"] = draw(positive)
    else:
        block["phase"] = draw(finite)
    return block


@st.composite
def controllers(draw):
    kind = draw(st.sampled_from(["ppc", "constant_gain"]))
    block = {"name": kind, "kinematics": "planar_two_link", "Gamma": draw(pair(positive)), "phi_hat0": draw(pair(positive))}
    block["k" if kind == "ppc" else "kappa"] = draw(pair(positive))
    if draw(st.booleans()):
        lo = [v * draw(st.floats(0.1, 1.0)) for v in block["phi_hat0"]]
        block["phi_bounds"] = [lo, [v + draw(positive) for v in block["phi_hat0"]]]
    if draw(st.booleans()):
        block["singular"] = draw(st.sampled_from(["stop", "hold"]))
        block["min_det"] = draw(st.floats(0, 1e-3))
    if kind == "ppc" and draw(st.booleans()):
        block["kappa_max"] = draw(positive)
    return block


@st.composite
def valid_scenarios(draw):
    timestep = draw(st.sampled_from([0.0005, 0.001, 0.002]))
    period = timestep * draw(st.integers(1, 5))
    data = {
        "name": draw(st.from_regex(r"[A-Za-z0-9_][A-Za-z0-9_.-]{0,20}", fullmatch=True)),
        "model": str(ROOT / "models" / "two_link.xml"),
        "joints": ["shoulder", "elbow"],
        "q0": draw(pair(finite)),
        "duration": draw(st.floats(min_value=period, max_value=100)),
        "timestep": timestep,
        "control_period": period,
        "engine": draw(st.sampled_from(["mujoco", "kinematic"])),
        "trajectory": draw(trajectories()),
        "controller": draw(controllers()),
        "bounds": {"Delta": draw(pair(positive))},
        "on_violation": draw(st.sampled_from(["stop", "continue"])),
    }
    for key, value in [("site", "end_effector"), ("task_axes", ["x", "y"]), ("description", "generated"),
                       ("actuators", ["shoulder_servo", "elbow_servo"]), ("output", {"dir": "out", "rrd": False})]:
        if draw(st.booleans()):
            data[key] = value
    return data


@given(valid_scenarios())
@SETTINGS
def test_valid_scenarios_load(data):
    s = parse_scenario(data, path="gen.yaml")
    assert isinstance(s, Scenario) and control_steps(s.duration, s.control_period) >= 1
    assert s.q0.shape == (2,) and np.all(s.bounds.rho0 > 0) and np.all(s.bounds.rho_inf > 0)
    for values in (s.bounds.rho0, s.bounds.rho_inf):  # a constant bound: rho0 = rho_inf = Delta
        np.testing.assert_array_equal(values, data["bounds"]["Delta"])
    again = loads_scenario(yaml.safe_dump(data), path="gen.yaml")  # and as YAML text
    assert again.controller_params == s.controller_params and again.trajectory == s.trajectory


def paths(data, prefix=()):
    """Every key path of a nested document (mappings and list items)."""
    out = []
    items = data.items() if isinstance(data, dict) else enumerate(data) if isinstance(data, list) else []
    for k, v in items:
        out.append((*prefix, k))
        out += paths(v, (*prefix, k))
    return out


def set_at(data, path, value):
    data = copy.deepcopy(data)
    node = data
    for p in path[:-1]:
        node = node[p]
    node[path[-1]] = value
    return data


def delete_at(data, path):
    data = copy.deepcopy(data)
    node = data
    for p in path[:-1]:
        node = node[p]
    del node[path[-1]]
    return data


NUMBER_PATHS = [("duration",), ("timestep",), ("bounds", "Delta", 0), ("controller", "Gamma", 1), ("q0", 0), ("trajectory", "radius")]
POSITIVE_PATHS = [("duration",), ("timestep",), ("control_period",), ("bounds", "Delta", 1), ("controller", "Gamma", 0)]
REQUIRED = [("model",), ("joints",), ("duration",), ("trajectory",), ("controller",), ("bounds",), ("bounds", "Delta"),
            ("controller", "name"), ("controller", "Gamma"), ("controller", "phi_hat0")]

junk = st.one_of(
    st.none(), st.booleans(), st.text(max_size=8), st.integers(-5, 5),
    st.floats(allow_nan=True, allow_infinity=True),
    st.lists(st.one_of(st.integers(), st.text(max_size=3), st.none()), max_size=4),
    st.dictionaries(st.text(max_size=4), st.integers(), max_size=3),
)


@st.composite
def invalid_scenarios(draw):
    """A valid scenario with one change that is certainly wrong."""
    data = draw(valid_scenarios())
    kind = draw(st.sampled_from(["delete", "unknown", "non_number", "non_positive", "non_finite", "name"]))
    if kind == "delete":
        path = draw(st.sampled_from(REQUIRED))
        return delete_at(data, path) if path[0] in data else data | {"duration": -1}
    if kind == "unknown":
        where = draw(st.sampled_from([(), ("bounds",), ("controller",), ("trajectory",)]))
        key = draw(st.text(min_size=1, max_size=10).filter(lambda k: (k not in ("name",) and not k.isidentifier()) or k.startswith("zz")))
        return set_at(data, (*where, key), 1) if where else {**data, key: 1}
    if kind == "non_number":
        if "radius" not in data["trajectory"]:
            data["trajectory"]["radius"] = 1.0  # unknown for a point: also invalid
        path = draw(st.sampled_from(NUMBER_PATHS))
        optional = path == ("timestep",)  # null: the model's own timestep, a valid choice
        value = draw(st.one_of(st.text(max_size=5), st.booleans(), st.lists(st.integers(), max_size=2),
                               *(() if optional else (st.none(),))))
        return set_at(data, path, value)
    if kind == "non_positive":
        return set_at(data, draw(st.sampled_from(POSITIVE_PATHS)), draw(st.floats(max_value=0, allow_nan=False)))
    if kind == "non_finite":
        return set_at(data, draw(st.sampled_from(NUMBER_PATHS)), draw(st.sampled_from([math.inf, -math.inf, math.nan])))
    return {**data, "name": draw(st.sampled_from(["", "../x", "a/b", ".hidden", "-x"]))}


@given(invalid_scenarios())
@SETTINGS
def test_invalid_scenarios_raise_scenario_error(data):
    try:
        parse_scenario(data, path="gen.yaml")
    except ScenarioError as exc:
        assert isinstance(exc, PpcError)
        lines = str(exc).split("\n")
        assert len(lines) == len(exc.problems) and all(line.startswith("gen.yaml: ") for line in lines)
    else:
        raise AssertionError(f"accepted an invalid scenario: {data}")


@given(valid_scenarios(), st.data())
@SETTINGS
def test_any_single_change_loads_or_raises_scenario_error(data, draw):
    path = draw.draw(st.sampled_from(paths(data)))
    changed = delete_at(data, path) if draw.draw(st.booleans()) else set_at(data, path, draw.draw(junk))
    try:
        assert isinstance(parse_scenario(changed, path="gen.yaml"), Scenario)
    except ScenarioError:
        pass


json_like = st.recursive(
    st.one_of(st.none(), st.booleans(), st.integers(), st.floats(), st.text(max_size=6)),
    lambda inner: st.one_of(st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=8), inner, max_size=4)),
    max_leaves=12,
)


@given(json_like)
@SETTINGS
def test_any_document_loads_or_raises_scenario_error(doc):
    try:
        parse_scenario(doc, path="gen.yaml")
    except ScenarioError:
        pass


@given(st.text(max_size=200))
@SETTINGS
def test_any_text_loads_or_raises_scenario_error(text):
    try:
        loads_scenario(text, path="gen.yaml")
    except ScenarioError:
        pass
