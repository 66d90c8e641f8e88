"""Loading scenario files: frozen objects, unknown keys and bad values named."""

import dataclasses

import numpy as np
import pytest

from ppc_mujoco.errors import ScenarioError
from ppc_mujoco.kernels import registered_controllers
from ppc_mujoco.simulation.prepare import prepare
from ppc_mujoco.spec.scenario import control_steps, load_scenario, loads_scenario

from .conftest import ROOT, SCENARIOS, short_scenario_text

#: The registered controllers as the messages list them (a new law is one more name here).
REGISTERED = ", ".join(registered_controllers())


def load_text(text, tmp_path, name="s.yaml"):
    text = text.replace("model: ../models/two_link.xml", f"model: {ROOT / 'models' / 'two_link.xml'}")
    path = tmp_path / name
    path.write_text(text)
    return load_scenario(path)


def test_paper_scenario_values():
    s = load_scenario(SCENARIOS / "paper.yaml")
    assert s.name == "paper" and s.engine == "mujoco" and s.timestep == s.control_period == 0.001
    assert prepare(s).scenario.n_steps == 20000 and prepare(s).scenario.substeps == 1
    np.testing.assert_array_equal(s.q0, [0.135, 1.82])
    np.testing.assert_array_equal(s.bounds.rho0, [0.02, 0.01])  # the paper's constant |e_i| < Delta_i
    np.testing.assert_array_equal(s.bounds.rho_inf, [0.02, 0.01])
    assert not s.bounds.time_varying and s.bounds.symmetric
    assert s.controller_params.k == [1.0, 1.0] and s.controller_params.Gamma == [30.0, 30.0]
    assert s.model_path == (ROOT / "models" / "two_link.xml").resolve()
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.duration = 3.0


@pytest.mark.parametrize(
    "old, new, key, words",
    [
        ("duration: 2.0", "durration: 2.0", "durration", "did you mean 'duration'"),
        ("  k: [1.0, 1.0]", "  k: [1.0, -1.0]", "controller.k[1]", "expected a number > 0, got -1.0"),
        ("  Delta: [0.02, 0.01]", "  Delta: [0.02, 0.0]", "bounds.Delta[1]", "expected a number > 0, got 0.0"),
        ("control_period: 0.001", "control_period: 0.0015", "control_period", "whole multiple of timestep"),
        ("  name: ppc ", "  name: pcc ", "controller.name", f"did you mean 'ppc'? (registered: {REGISTERED})"),
        ("  name: paper_circle", "  name: spiral", "trajectory.name", "paper_circle"),
        ("  Gamma: [30.0, 30.0]", "  Gamma: [30.0]", "controller.Gamma", "expected 2 values (L1, L2), got 1"),
        ("q0: [0.135, 1.82]", "q0: [0.135, abc]", "q0[1]", "expected a number, got 'abc'"),
        ("engine: mujoco", "engine: bullet", "engine", "'mujoco' or 'kinematic', got 'bullet'"),
        # the controller model against the arm, at load time (before any model is compiled)
        ("  name: ppc ", "  name: ppc_redundant ", "controller.name",
         "is for redundant arms (more joints than task axes), got 2 joints for 2 task axes; use ppc"),
    ],
)
def test_bad_values_name_the_key(tmp_path, old, new, key, words):
    text = short_scenario_text(2.0, **{old: new})
    with pytest.raises(ScenarioError) as info:
        load_text(text, tmp_path)
    msg = str(info.value)
    assert str(tmp_path / "s.yaml") in msg
    assert f": {key}: " in msg, msg
    assert words in msg, msg


def test_yaml_syntax_error_gives_line(tmp_path):
    with pytest.raises(ScenarioError, match=r"YAML syntax error: line 4, column 1: expected .,. or .]."):
        load_text("name: x\nmodel: a\njoints: [a, b\n", tmp_path)


def test_start_outside_the_bound_is_refused(tmp_path):
    text = short_scenario_text(2.0, **{"  Delta: [0.02, 0.01]": "  Delta: [0.02, 0.001]"})
    s = load_text(text, tmp_path)
    with pytest.raises(ScenarioError, match=r"q0: \|e_2\(0\)\| = 0.00159.* bounds.Delta\[1\] = 0.001 m \(outside by 0.000593 m\)"):
        prepare(s)


def test_missing_site_lists_the_sites(tmp_path):
    s = load_text(short_scenario_text(2.0, **{"site: end_effector": "site: tip"}), tmp_path)
    with pytest.raises(ScenarioError, match=r"site: no site 'tip'.*sites there: end_effector"):
        prepare(s)


def test_missing_model_file(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(short_scenario_text(2.0, **{"two_link.xml": "nope.xml"}))
    with pytest.raises(ScenarioError, match=r"model: expected an MJCF file, but .*nope.xml does not exist"):
        prepare(load_scenario(path))


def test_loads_scenario_from_text():
    s = loads_scenario(short_scenario_text(1.0), path=SCENARIOS / "inline.yaml")
    assert s.name == "paper" and control_steps(s.duration, s.control_period) == 1000
