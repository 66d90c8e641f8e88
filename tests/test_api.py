"""The Python API (``ppc_mujoco.run``, ``sweep``, ``load_scenario``, ``read_recording``):
the same run as the command line, as arrays; overrides validated and blamed on themselves;
``plot`` drawing the bounds and errors a recording holds."""

from __future__ import annotations

import numpy as np
import pytest

import ppc_mujoco as ppc
from ppc_mujoco.apps import plots
from ppc_mujoco.simulation.record import STEP_NAMES
from ppc_mujoco.spec.variants import variant

from .conftest import ROOT, SCENARIOS


def test_the_curated_names_exist():
    assert set(ppc.__all__) >= {"run", "sweep", "load_scenario", "read_recording", "Result", "Scenario", "__version__"}
    for name in ppc.__all__:
        assert getattr(ppc, name) is not None, name


def test_run_gives_the_recorded_arrays_events_metrics_and_frames(tmp_path):
    res = ppc.run("paper_constant_gain", overrides={"duration": 1.0}, out=tmp_path, rrd=False)
    assert res.status == "completed" and res.success and res.metrics.steps == 1000
    assert res.t.shape == (1000,) and res.q.shape == (1000, 2) and res.phi_hat.shape == (1000, 2)
    assert set(res.steps) == set(STEP_NAMES)
    assert [e.kind for e in res.events][:1] == ["bound_crossed"]  # the constant gain leaves its bound at 0.165 s
    assert res.files == (tmp_path / "paper_constant_gain.mcap",)
    rec = ppc.read_recording(res.files[0])
    for name in STEP_NAMES:  # the arrays are what the MCAP file holds
        np.testing.assert_array_equal(res.steps[name], rec.steps[name], err_msg=name)
    df = res.to_pandas()
    assert list(df.columns[:5]) == ["t", "q_shoulder", "q_elbow", "qdot_shoulder", "qdot_elbow"]
    assert {"e_true_x", "e_true_y", "phi_hat_L1", "phi_hat_L2", "lyapunov"} <= set(df.columns) and len(df) == 1000
    pl = pytest.importorskip("polars")
    frame = res.to_polars()
    assert isinstance(frame, pl.DataFrame) and frame.shape == (1000, len(df.columns))
    with pytest.raises(AttributeError, match="step fields: t, q"):
        res.e_bogus  # noqa: B018


def test_run_without_out_writes_nothing_and_engine_overrides(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    res = ppc.run(SCENARIOS / "paper.yaml", overrides={"duration": 0.2}, engine="kinematic")
    assert res.scenario.engine == "kinematic" and res.files == () and list(tmp_path.iterdir()) == []
    assert res.scenario.n_steps == res.metrics.steps == 200  # what was run: the resolved scenario
    np.testing.assert_array_equal(res.tau_servo, 0.0)  # no servo under the kinematic engine
    np.testing.assert_array_equal(res.tau_acting, 0.0)


def test_overrides_of_a_scenario_keep_the_engine_chosen_in_memory():
    kinematic = ppc.load_scenario("paper").with_engine("kinematic")
    shorter = ppc.load_scenario(kinematic, {"duration": 0.1})  # was read again from the text: mujoco
    assert (shorter.engine, shorter.duration) == ("kinematic", 0.1)
    assert ppc.load_scenario(kinematic, {"engine": "mujoco"}).engine == "mujoco"  # unless an override sets it


def test_a_bad_override_is_blamed_on_the_override_not_the_file():
    with pytest.raises(ppc.ScenarioError) as info:
        ppc.load_scenario("paper", {"controller.Gama": [1.0, 1.0]})
    text = str(info.value)
    assert text.startswith(f"{SCENARIOS / 'paper.yaml'}, overrides: controller.Gama: unknown key; did you mean 'Gamma'?")
    assert "(the override 'controller.Gama' = [1.0, 1.0], not paper.yaml)" in text
    with pytest.raises(ppc.ScenarioError, match=r"overrides: bounds.Delta\[1\]: .* \(the override 'bounds.Delta'"):
        variant(SCENARIOS / "paper.yaml", {"bounds.Delta": [0.02, -1.0]})


def test_sweep_returns_rows(tmp_path):
    sweep_file = tmp_path / "small.yaml"
    sweep_file.write_text(f"name: small\nbase: {SCENARIOS / 'paper.yaml'}\nseed: 3\nn: 3\nset: {{duration: 0.3}}\n"
                          "vary:\n  controller.phi_hat0: uniform([0.2, 0.2], [0.8, 0.8])\n")
    rows = ppc.sweep(sweep_file)
    assert len(rows.rows) == 3 and rows.path is None and rows.aggregate["runs"] == 3
    assert list(rows.to_pandas()["run"]) == [0, 1, 2]
    written = ppc.sweep(sweep_file, out=tmp_path / "out")
    assert written.path == tmp_path / "out" / "small.csv" and written.path.is_file()


def test_plot_draws_the_recorded_asymmetric_funnel_and_true_against_measured(tmp_path):
    funnel = ppc.read_recording(ppc.run("funnel", overrides={"duration": 1.0}, out=tmp_path, rrd=False).files[0])
    fig = plots._tracking_error([funnel])
    delta = funnel.steps["delta"]
    for i, factor in enumerate((1.0, 0.5)):  # funnel.yaml: lower: [1.0, 0.5]
        lines = fig.axes[i].get_lines()
        ys = [line.get_ydata() for line in lines]
        assert any(np.allclose(y, 1e3 * delta[:, i]) for y in ys)
        assert any(np.allclose(y, -1e3 * factor * delta[:, i]) for y in ys), f"lower bound of e{i + 1}"
        assert np.any(np.diff(delta[:, i]) < 0)  # time-varying: the funnel shrinks
    noisy = ppc.run("paper", overrides={"duration": 0.5, "sensing.seed": 1, "sensing.camera.noise": 0.001},
                    out=tmp_path, rrd=False)
    rec = ppc.read_recording(noisy.files[0])
    fig = plots._tracking_error([rec])
    labels = [line.get_label() for line in fig.axes[0].get_lines()]
    assert "e₁ true" in labels and "e₁ measured" in labels
    drawn = {line.get_label(): line.get_ydata() for line in fig.axes[0].get_lines()}
    np.testing.assert_allclose(drawn["e₁ true"], 1e3 * rec.steps["e_true"][:, 0])
    np.testing.assert_allclose(drawn["e₁ measured"], 1e3 * rec.steps["e"][:, 0])
    assert ROOT.is_dir()


def test_a_results_scenario_runs_again_as_it_was_asked():
    # Result.scenario is the resolved scenario (the model's timestep filled in): given back to
    # run or load_scenario it is the same run (it raised TypeError once it was resolved)
    res = ppc.run(SCENARIOS / "paper.yaml", overrides={"duration": 0.2, "timestep": None, "control_period": None},
                  engine="kinematic")
    again = ppc.run(res.scenario)
    assert again.scenario.engine == "kinematic" and again.scenario.timestep == res.scenario.timestep
    np.testing.assert_array_equal(again.e_true, res.e_true)
    shorter = ppc.load_scenario(res.scenario, {"duration": 0.1})
    assert shorter.duration == 0.1 and shorter.timestep is None
