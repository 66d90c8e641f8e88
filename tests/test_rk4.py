"""RK4 is not what the loop steps: it writes the command between MuJoCo's ``mj_step1`` and
``mj_step2``, and ``mj_step2`` integrates RK4 by Euler. A scenario asking for RK4 is refused
naming the key; a model whose own ``<option integrator>`` is RK4 is stepped by Euler and every
report says so (the notes, the recording's ``model_options``, the servo check's stability
limit: Euler's 2, not RK4's 2.785)."""

import json

import mujoco
import numpy as np
import pytest

from ppc_mujoco.cli import main
from ppc_mujoco.errors import ScenarioError
from ppc_mujoco.simulation.engine import simulate
from ppc_mujoco.simulation.prepare import prepare
from ppc_mujoco.sinks.mcap import McapSink
from ppc_mujoco.spec.scenario import load_scenario, loads_scenario

from .conftest import SCENARIOS, read_generic
from .test_servo_sanity import write

#: kv of the light arm's servos for h·kv/M ≈ 2.39: unstable under Euler (past 2), inside RK4's 2.785.
KV_BETWEEN = 0.146


def rk4_arm(tmp_path, extra=""):
    tmp_path.mkdir(parents=True, exist_ok=True)
    path = write(tmp_path, kv=KV_BETWEEN, extra=extra)
    model = tmp_path / "light.xml"
    model.write_text(model.read_text().replace('<option timestep="0.002"/>', '<option timestep="0.002" integrator="RK4"/>'))
    return path


def test_a_scenario_asking_for_rk4_is_refused_in_one_line_naming_the_key(tmp_path, capsys):
    text = (SCENARIOS / "paper.yaml").read_text() + "\nphysics: {integrator: rk4}\n"
    with pytest.raises(ScenarioError) as caught:
        loads_scenario(text, path=tmp_path / "mine.yaml")
    assert caught.value.key == "physics.integrator"
    assert "rk4 is not stepped here" in str(caught.value) and "mj_step2 integrates it by Euler" in str(caught.value)
    assert "use euler, implicit or implicitfast" in str(caught.value)
    path = tmp_path / "mine.yaml"
    path.write_text(text)
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"ppc-mujoco: error: {path}: physics.integrator: "), err


def test_a_models_rk4_is_stepped_by_euler_and_said_so_in_the_notes_the_recording_and_the_servo_check(tmp_path, capsys):
    path = rk4_arm(tmp_path)
    setup = prepare(load_scenario(path))
    assert setup.arm.model.opt.integrator == mujoco.mjtIntegrator.mjINT_EULER
    assert any(n.startswith("option integrator: euler, not the model's rk4: ") for n in setup.notes), setup.notes
    assert main(["validate", str(path)]) == 0
    out = capsys.readouterr().out
    assert "h·kv/M = 2.39" in out and "euler integrator, stable below 2," in out and "its velocity loop diverges" in out, out
    out_file = tmp_path / "light.mcap"
    result = simulate(load_scenario(path), sinks=[McapSink(out_file)])
    meta = read_generic(out_file)[2]["ppc_mujoco"]
    assert json.loads(meta["model_options"])["integrator"] == "euler"
    assert "integrator" not in meta.get("options_overridden", "").split(",")  # the user asked for nothing
    # the motion the check predicts: the servo's loop grows until its force limits (±5 N m)
    tau = result.log.column("tau_acting")
    assert np.mean(np.abs(tau) >= 5.0 - 1e-9) > 0.3


def test_stepping_a_models_rk4_by_euler_is_what_the_split_step_did_to_the_bit(tmp_path):
    """The RK4 model's run and the same run with ``physics: {integrator: euler}`` are one
    motion, bit for bit: setting the model's option to Euler changed no step, only what is said."""
    as_model = simulate(load_scenario(rk4_arm(tmp_path / "model")))
    as_euler = simulate(load_scenario(rk4_arm(tmp_path / "euler", extra="physics: {integrator: euler}")))
    for name in ("q", "qdot", "x_true", "u", "tau_acting"):
        assert np.array_equal(as_model.log.column(name), as_euler.log.column(name)), name
