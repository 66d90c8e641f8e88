"""Bad input on the command line: one line naming what is wrong (the option, the file, the
key), exit code 2 (4 for an output that cannot be written), no traceback, nothing run.
Each case was a traceback, a several-line message or a misleading cause before."""

from __future__ import annotations

import dataclasses
import socket

import pytest

from ppc_mujoco.api import load_scenario as api_load_scenario
from ppc_mujoco.apps.summary import format_summary
from ppc_mujoco.cli import main
from ppc_mujoco.simulation.engine import simulate

from .conftest import ROOT, SCENARIOS


def one_line(capsys) -> str:
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err + captured.out
    lines = captured.err.splitlines()
    assert len(lines) == 1, captured.err
    return lines[0]


def run_main(*argv) -> int:
    try:
        return main(list(argv))
    except SystemExit as exc:  # argparse exits
        return int(exc.code or 0)


@pytest.mark.parametrize("argv, words", [
    (["run", "paper", "--engine", "mujuco"], "argument --engine: invalid choice: 'mujuco'"),
    (["run", "paper", "--every", "0"], "argument --every: expected a whole number >= 1, got '0'"),
    (["run"], "the following arguments are required: scenario"),
    (["validate", "paper", "--engine", "kinemat"], "argument --engine: invalid choice"),
])
def test_an_option_argparse_refuses_is_one_line_pointing_to_help(capsys, argv, words):
    assert run_main(*argv) == 2
    line = one_line(capsys)
    assert line.startswith(f"ppc-mujoco {argv[0]}: error: ") and words in line
    assert line.endswith(f"see ppc-mujoco {argv[0]} --help")


def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])  # free, and closed again: nothing listens there


@pytest.mark.parametrize("url, words", [
    ("foo", "not a Rerun viewer URL"),
    ("rerun+http://127.0.0.1:{port}/proxy", "no viewer answers at 127.0.0.1:{port}"),
])
def test_connect_to_no_viewer_is_refused_before_the_run(capsys, tmp_path, url, words):
    port = _closed_port()
    url, words = url.format(port=port), words.format(port=port)
    assert run_main("run", "paper", "--connect", url, "--out", str(tmp_path / "out")) == 2
    line = one_line(capsys)
    assert line.startswith(f"ppc-mujoco: error: --connect {url}: ") and words in line
    assert not (tmp_path / "out").exists()  # nothing ran


def test_bind_to_an_address_not_of_this_machine(capsys, tmp_path):
    assert run_main("run", "paper", "--serve-web", "--no-open", "--bind", "10.255.255.1", "--out", str(tmp_path / "out")) == 2
    assert one_line(capsys).startswith("ppc-mujoco: error: --bind 10.255.255.1: ")


def test_init_into_a_file(capsys, tmp_path):
    target = tmp_path / "afile"
    target.write_text("")
    assert run_main("init", str(target)) == 2
    assert one_line(capsys) == f"ppc-mujoco: error: {target}: not a folder (init copies the shipped scenarios and models into a folder)"


def test_an_out_that_is_a_file_says_so(capsys, tmp_path):
    target = tmp_path / "afile"
    target.write_text("")
    assert run_main("run", "paper", "--out", str(target), "-q") == 4
    assert f"{target} is a file, not a folder; nothing was run" in one_line(capsys)
    assert run_main("plot", str(ROOT / "recordings" / "paper.mcap"), "--out", str(target)) == 4
    assert one_line(capsys) == f"ppc-mujoco: error: cannot write {target}: {target} is a file, not a folder"


def test_a_recording_given_as_a_scenario(capsys):
    mcap = ROOT / "recordings" / "paper.mcap"
    assert run_main("check", str(mcap), "--against", str(mcap)) == 2
    assert one_line(capsys).startswith(f"ppc-mujoco: error: {mcap}: not a scenario file (YAML text): it is not UTF-8")


def test_a_scenario_named_by_its_file_name_from_the_root(capsys, monkeypatch):
    monkeypatch.chdir(ROOT)
    assert run_main("run", "paper.yaml") == 2
    assert one_line(capsys) == ("ppc-mujoco: error: paper.yaml: no such file "
                                "(did you mean scenarios/paper.yaml or the shipped scenario 'paper'?)")


@pytest.mark.parametrize("ratio", [0.9995, 0.99996, 0.9999999, 1.0 - 2e-9])
def test_a_bound_held_by_a_hair_is_not_printed_as_reached(ratio):
    # The printing logic on a constructed value: a real run that lands this close to its bound
    # is balanced on a chaotic hair (which MuJoCo version, which CPU), so the run is a short real
    # one and its figures are set to a bound held by a hair on e2.
    result = simulate(api_load_scenario("paper", {"duration": 0.05}), keep_log=False)
    m = result.metrics
    max_ratio = m.max_ratio.copy()
    max_ratio[1] = ratio
    metrics = dataclasses.replace(m, max_ratio=max_ratio, margin=1.0 - max_ratio)
    assert metrics.held[1]
    summary = format_summary(dataclasses.replace(result, metrics=metrics))
    row = next(line for line in summary.splitlines() if line.strip().startswith("e2"))
    assert "1.000 " not in row and "held" in row, row
    shown = row.split()[3]
    assert float(shown) < 1.0 and abs(float(shown) - ratio) <= 10 ** -(len(shown.split(".")[1])), (shown, ratio)
    margin = next(line for line in summary.splitlines() if "margin:" in line)
    assert "+0.000 " not in margin and "+0.000," not in margin and "+0.000)" not in margin, margin


def test_a_bound_reached_exactly_is_printed_as_reached():
    result = simulate(api_load_scenario("paper", {"duration": 0.05}), keep_log=False)
    m = result.metrics
    max_ratio = m.max_ratio.copy()
    max_ratio[1] = 1.0
    summary = format_summary(dataclasses.replace(result, metrics=dataclasses.replace(m, max_ratio=max_ratio, margin=1.0 - max_ratio)))
    row = next(line for line in summary.splitlines() if line.strip().startswith("e2"))
    assert row.split()[3] == "1.000", row


def test_a_study_file_with_a_misspelt_key(capsys, tmp_path):
    path = tmp_path / "camera.yaml"
    path.write_text((SCENARIOS / "studies" / "camera.yaml").read_text().replace("population:", "populaton:", 1))
    assert run_main("study", str(path), "--out", str(tmp_path / "out")) == 2
    line = one_line(capsys)  # the typo, with its nearest key; not the "missing" line of that key
    assert line.startswith(f"ppc-mujoco: error: {path}: populaton: unknown key; did you mean 'population'?"), line
    assert not (tmp_path / "out").exists()


def test_study_laws_names_the_shipped_laws_file_in_one_line(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # no ./scenarios/studies/: the shipped laws.yaml
    assert run_main("study", "laws", "--out", str(tmp_path / "out")) == 2
    line = one_line(capsys)  # was 17 lines, one per key of a study the laws file does not have
    assert line.endswith("laws.yaml: this is a laws file (the laws the studies compare, named by a study's laws: key), "
                         "not a study; studies: arms, baseline, camera, control_period, monte_carlo, sensitivity, servo"), line
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("command, given, words", [
    ("sweep", "paper.yaml", "model: this is a scenario file (one run: model, trajectory, controller, ...), not a sweep file; "
                            "run it with `ppc-mujoco run {path}` or name it as the base: of a sweep"),
    ("run", "sweeps/phi_hat0.yaml", "vary: this is a sweep file (a base: scenario and what to vary: over it), not a "
                                    "scenario file; run it with `ppc-mujoco sweep {path}`"),
    ("study", "paper.yaml", "model: this is a scenario file (one run: model, trajectory, controller, ...), not a study file; "
                            "run it with `ppc-mujoco run {path}`"),
    ("run", "studies/servo.yaml", "study: this is a study file (study:, base: and blocks:), not a scenario file; "
                                  "run it with `ppc-mujoco study {path}`"),
    ("sweep", "studies/laws.yaml", "this is a laws file (the laws the studies compare, named by a study's laws: key), "
                                   "not a sweep file"),
])
def test_a_file_given_to_the_wrong_command_is_named_as_what_it_is(capsys, tmp_path, command, given, words):
    path = SCENARIOS / given  # was one line per key the command did not expect (14 for a scenario given as a sweep)
    assert run_main(command, str(path), "--out", str(tmp_path / "out")) == 2
    assert one_line(capsys) == f"ppc-mujoco: error: {path}: " + words.format(path=path)
    assert not (tmp_path / "out").exists()
