"""A run's figures (``result.metrics``, kept by the loop as the run goes) against the log of
the same run worked out by hand; the tau field and the metadata of a recording; fair
baselines and the study runner (the command line, ``ppc_mujoco.cli.main``)."""

import dataclasses
import json

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from ppc_mujoco.apps.baseline import match_baseline
from ppc_mujoco.cli import main
from ppc_mujoco.maths.stats import wilson_interval
from ppc_mujoco.simulation.engine import simulate
from ppc_mujoco.simulation.record import FIGURE_FIELDS
from ppc_mujoco.simulation.results import Metrics
from ppc_mujoco.sinks.mcap import METADATA_NAME, RESULT_METADATA_NAME, STEP_TOPIC, McapSink
from ppc_mujoco.spec.scenario import load_scenario
from ppc_mujoco.spec.variants import variant
from ppc_mujoco.version import __version__, dependency_versions

from .conftest import ROOT, SCENARIOS

PAPER = SCENARIOS / "paper.yaml"
NEAR = 0.9  # "near the bound": |e_i| >= 90 % of its active bound


def by_hand(result) -> dict:
    """Every figure of ``Metrics`` from the run's log: on ``e_true``, against the bound
    active at each step (the logged upper bound ``delta`` where e >= 0, ``lower * delta`` below)."""
    log, s = result.log, result.scenario
    period = s.control_period
    e, e_seen, up = log.column("e_true"), log.column("e"), log.column("delta")
    low = s.bounds.lower * up
    ratio = np.where(e >= 0, e / up, -e / low)
    ratio_seen = np.where(e_seen >= 0, e_seen / up, -e_seen / low)
    u, kappa, v = log.column("u"), log.column("kappa"), log.column("lyapunov")
    crossed = ratio >= 1.0
    first = np.array([log.t[np.argmax(crossed[:, i])] if crossed[:, i].any() else np.nan for i in range(e.shape[1])])
    return {
        "steps": log.count,
        "period": period,
        "max_abs_e": np.abs(e).max(axis=0),
        "rms_e": np.sqrt(np.mean(e**2, axis=0)),
        "final_e": e[-1],
        "max_ratio": ratio.max(axis=0),
        "margin": 1.0 - ratio.max(axis=0),
        "first_crossing": first,
        "u_peak": np.abs(u).max(axis=0),
        "u_rms": np.sqrt(np.mean(u**2, axis=0)),
        "effort": period * np.sum(u**2),  # ∫‖u‖² dt of the held command
        "kappa_peak": kappa.max(axis=0),
        "time_near_bound": period * np.sum(ratio >= NEAR, axis=0),
        "time_near_any": period * np.sum(np.any(ratio >= NEAR, axis=1)),
        "time_measured_at_pole": period * np.sum(np.any(ratio_seen >= 1.0, axis=1)),
        "phi_final": log.column("phi_hat")[-1],
        "v_max_rise": np.diff(v).max(),
    }


EXACT = ("steps", "period", "max_abs_e", "final_e", "max_ratio", "margin", "first_crossing", "u_peak", "kappa_peak", "phi_final",
         "v_max_rise")


def check_metrics(result) -> Metrics:
    m = result.metrics
    want = by_hand(result)
    assert set(want) <= set(Metrics.__dataclass_fields__)
    for name, value in want.items():
        got = getattr(m, name)
        if name in EXACT:  # maxima, last values, counts: the same numbers
            np.testing.assert_array_equal(got, value, err_msg=name)
        else:  # sums (the loop adds step by step, NumPy pairwise)
            np.testing.assert_allclose(got, value, rtol=1e-12, atol=1e-15, err_msg=name)
    assert m.margin_min == pytest.approx(float(np.min(want["margin"])), abs=0)
    np.testing.assert_array_equal(m.held, np.isnan(want["first_crossing"]))
    row = m.row()
    assert row["effort"] == m.effort and row["margin_min"] == m.margin_min
    assert row["u_peak"] == float(np.max(m.u_peak)) and row["kappa_peak"] == float(np.max(m.kappa_peak))
    for i, x in enumerate(m.margin):
        assert row[f"margin_{i + 1}"] == float(x)
    return m


@pytest.fixture(scope="module")
def paper_run():
    return simulate(variant(PAPER, {"duration": 3.0}))


def test_paper_metrics_by_hand(paper_run):
    m = check_metrics(paper_run)
    assert m.steps == 3000 and np.all(m.held) and m.margin_min > 0.1
    assert np.all(m.time_near_bound == 0) and m.time_measured_at_pole == 0
    # the barrier gain grew above k = 1 at the start, where e was largest
    assert np.all(m.kappa_peak > 1.0)


@pytest.mark.parametrize("on_violation", ["stop", "continue"])
def test_soft_servo_metrics_by_hand_when_the_bound_breaks(on_violation):
    r = simulate(variant(SCENARIOS / "soft_servo.yaml", {"duration": 3.0, "on_violation": on_violation}))
    m = check_metrics(r)
    assert not np.all(m.held) and m.margin_min < 0
    crossings = [ev.t for ev in r.events if ev.kind == "bound_crossed"]
    assert np.nanmin(m.first_crossing) == pytest.approx(min(crossings), abs=1e-12)
    if on_violation == "stop":  # the crossing step is the last one recorded, and counted
        assert r.status == "stopped" and r.log.t[-1] == pytest.approx(np.nanmin(m.first_crossing), abs=1e-12)
    else:
        assert r.status == "completed" and m.steps == 3000 and m.time_near_any > 0


def test_funnel_margin_is_judged_against_the_bound_at_each_step():
    r = simulate(load_scenario(SCENARIOS / "funnel.yaml"))
    m = check_metrics(r)
    assert r.success and np.all(m.held)
    assert m.margin_min == pytest.approx(0.083, abs=2e-3)
    # against rho(0) (the loose start) the same run would look far safer: not what is reported
    e, rho0 = r.log.column("e_true"), r.scenario.bounds.rho0
    assert np.min(1 - np.abs(e).max(axis=0) / rho0) > 0.3
    assert np.all(m.time_near_bound[1] > 0)  # e2 comes close to the shrinking bound


def test_wilson_interval():
    lo, hi = wilson_interval(0, 30)
    assert lo == 0 and hi == pytest.approx(0.1135, abs=1e-4)
    lo, hi = wilson_interval(5, 20)
    assert (lo, hi) == (pytest.approx(0.1119, abs=1e-4), pytest.approx(0.4687, abs=1e-4))
    assert wilson_interval(0, 0) == (0.0, 1.0)


def test_recording_has_tau_metrics_and_settings(tmp_path):
    sc = variant(PAPER, {"duration": 0.5, "physics.forcerange": [-5.0, 5.0], "sensing.camera.noise": 1e-4,
                         "sensing.seed": 3})
    path = tmp_path / "r.mcap"
    r = simulate(sc, sinks=[McapSink(path)])
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        steps = [d for _, _, _, d in reader.iter_decoded_messages(topics=[STEP_TOPIC])]
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    tau = np.array([s.tau_servo for s in steps])
    np.testing.assert_array_equal(tau, r.log.column("tau_servo"))
    assert np.abs(tau).max() <= 5.0
    np.testing.assert_array_equal(np.array([s.e_true for s in steps]), r.log.column("e_true"))
    info = meta[METADATA_NAME]
    assert json.loads(info["physics"]) == {"forcerange": [-5.0, 5.0]}
    sensing = json.loads(info["sensing"])
    assert sensing["seed"] == 3 and sensing["camera_noise"] == [1e-4, 1e-4]
    # the figures of a run with sensing: judged on e_true, the pole time on the measured e
    m = check_metrics(r)
    res = meta[RESULT_METADATA_NAME]
    row = m.row()
    assert float(res["metric.effort"]) == row["effort"] and float(res["metric.margin_min"]) == row["margin_min"]
    assert float(res["metric.time_measured_at_pole"]) == row["time_measured_at_pole"]


def test_paper_run_without_settings_records_them_as_off(tmp_path):
    path = tmp_path / "p.mcap"
    simulate(variant(PAPER, {"duration": 0.05}), sinks=[McapSink(path)])
    with open(path, "rb") as f:
        meta = {m.name: m.metadata for m in make_reader(f).iter_metadata()}
    assert json.loads(meta[METADATA_NAME]["physics"]) == {} and json.loads(meta[METADATA_NAME]["sensing"]) == {}


@pytest.fixture
def short_paper(tmp_path):
    path = tmp_path / "short.yaml"
    text = PAPER.read_text().replace("duration: 20.0", "duration: 1.0").replace("name: paper\n", "name: short\n")
    path.write_text(text.replace("model: ../models/two_link.xml", f"model: {ROOT / 'models' / 'two_link.xml'}"))
    return path


@pytest.mark.parametrize("match", ["peak_kappa", "feedback_effort"])
def test_baseline_cli_matches_the_reference(short_paper, tmp_path, match, capsys):
    out = tmp_path / "out"
    code = main(["baseline", str(short_paper), "--match", match, "--out", str(out), "--no-rrd"])
    printed = capsys.readouterr()
    assert code == 0, printed.err
    written = out / f"short_matched_{match}.yaml"
    assert written.is_file() and (out / f"short_matched_{match}.mcap").is_file()
    ref = simulate(variant(short_paper))
    ref_m = check_metrics(ref)
    matched = load_scenario(written)  # a valid scenario file on its own
    assert matched.controller_name == "constant_gain"
    got = simulate(matched)
    m = check_metrics(got)
    if match == "peak_kappa":
        np.testing.assert_allclose(matched.controller_params.kappa, ref_m.kappa_peak)
        np.testing.assert_allclose(m.kappa_peak, ref_m.kappa_peak)
    else:
        assert float(m.feedback_effort) == pytest.approx(float(ref_m.feedback_effort), rel=1e-3)
    assert "constant_gain, matched" in printed.out and "reference: ppc" in printed.out


def test_baseline_of_a_model_in_an_installed_package_keeps_its_package_path(tmp_path, capsys):
    # reacher.yaml names gymnasium's reacher.xml as package:...; the matched file made it a path
    # relative to the output folder (../package:gymnasium/...), which no file is
    pytest.importorskip("gymnasium")
    short = tmp_path / "reacher.yaml"
    short.write_text((SCENARIOS / "reacher.yaml").read_text().replace("duration: 20.0", "duration: 1.0"))
    code = main(["baseline", str(short), "--match", "peak_kappa", "--out", str(tmp_path / "out"), "--no-rrd", "--no-mcap"])
    assert code == 0, capsys.readouterr().err
    matched = load_scenario(tmp_path / "out" / "reacher_matched_peak_kappa.yaml")
    assert matched.model_path == load_scenario(SCENARIOS / "reacher.yaml").model_path


def test_a_baseline_matches_on_runs_stopped_at_their_first_crossing():
    """The feedback effort of the paper run is matched by a constant gain that holds (κ ≈ 13.9
    c k, as the baseline study's table gives), not by a gain so low that the arm leaves the
    bound in 0.16 s and the motion after the break makes up the effort (κ ≈ 0.153, margin −8.4:
    what the search found when its runs carried on past the break)."""
    b = match_baseline(PAPER, "feedback_effort")
    assert np.all(np.isnan(b.matched_metrics.first_crossing)), b.matched_metrics.first_crossing
    assert np.all(np.asarray(b.matched_metrics.margin) > 0), b.matched_metrics.margin
    assert float(b.matched_metrics.feedback_effort) == pytest.approx(float(b.reference_metrics.feedback_effort), rel=1e-3)


def test_baseline_cli_bad_input_is_one_line(tmp_path, capsys):
    code = main(["baseline", str(tmp_path / "missing.yaml")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "missing.yaml" in err


def test_study_writes_its_tables_and_figure_into_out_and_nothing_else(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    study = tmp_path / "tiny.yaml"
    study.write_text(
        f"study: monte_carlo\nbase: {PAPER}\nlaws: {SCENARIOS / 'studies' / 'laws.yaml'}\nduration: 0.5\n"
        "set: {engine: kinematic}\npopulation: {n: 3, seed: 1, phi_hat0: [[0.3, 0.3], [0.9, 0.9]]}\n"
        "blocks:\n  - {kind: rate, name: nominal, laws: [ppc, constant_gain_peak_kappa]}\n"
    )
    code = main(["study", str(study), "--out", str(tmp_path / "out"), "-q"])
    printed = capsys.readouterr()
    assert code == 0, printed.err
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["tiny.png", "tiny_nominal.csv", "tiny_versions.json"]
    assert (tmp_path / "out" / "tiny.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    lines = (tmp_path / "out" / "tiny_nominal.csv").read_text().splitlines()
    assert len(lines) == 1 + 2 * 3  # a row per law and draw
    assert "ppc: 0/3 = 0.0 %" in printed.out
    assert json.loads((tmp_path / "out" / "tiny_versions.json").read_text()) == {"ppc_mujoco": __version__,
                                                                                 **dependency_versions()}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "tiny.yaml"]  # nothing else written (no runs/)


def test_golden_update_studies_rewrites_the_committed_tables_and_figure_of_a_checkout(tmp_path, monkeypatch, capsys):
    """The one way to rewrite committed study tables: ``golden update --studies`` re-runs the
    checkout's study file into ``recordings/studies/`` and its figure into ``docs/figures/``."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "recordings").mkdir()
    studies = tmp_path / "scenarios" / "studies"
    studies.mkdir(parents=True)
    (studies / "monte_carlo.yaml").write_text(
        f"study: monte_carlo\nbase: {PAPER}\nlaws: {SCENARIOS / 'studies' / 'laws.yaml'}\nduration: 0.3\n"
        "set: {engine: kinematic}\npopulation: {n: 2, seed: 1}\nblocks:\n  - {kind: rate, name: nominal, laws: [ppc]}\n"
    )
    assert main(["golden", "update", "monte_carlo", "--studies", "--root", str(tmp_path)]) == 0
    table = tmp_path / "recordings" / "studies" / "monte_carlo_nominal.csv"
    assert table.is_file() and (tmp_path / "docs" / "figures" / "monte_carlo.png").is_file()
    assert f"{table}: new" in capsys.readouterr().out
    assert main(["golden", "update", "monte_carlo", "--studies", "--root", str(tmp_path)]) == 0
    assert f"{table}: unchanged" in capsys.readouterr().out
    assert main(["golden", "update", "no_such_study", "--studies", "--root", str(tmp_path)]) == 2


def test_the_running_figures_and_metrics_name_a_quantity_the_same_way():
    """A figure the loop keeps and the metric made from it as it is (a peak, the largest rise of
    V, a first crossing, a last value) have one name, the metric's: the step table said
    ``peak_u`` where ``Metrics`` says ``u_peak``. Sums and counts (``sumsq_*``, ``near``) are
    what a metric is computed from, not the metric, and keep their own names."""
    metric_names = {f.name for f in dataclasses.fields(Metrics)}
    kept_as_is = [f.name for f in FIGURE_FIELDS if not f.name.startswith(("sumsq_", "near", "at_pole", "rows", "tail_", "v_last",
                                                                            "u_last"))]
    assert set(kept_as_is) <= metric_names, sorted(set(kept_as_is) - metric_names)
