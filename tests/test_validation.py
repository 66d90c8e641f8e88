"""Bad input as a user meets it: `ppc-mujoco validate` and `run` on broken scenario
files, one line per problem naming the file, the key, the bad value and what was
expected; exit 2, never a traceback. Plus the published JSON Schema."""

import json
import shutil
import subprocess
import sys

import jsonschema
import pytest
import yaml

from ppc_mujoco.cli import main
from ppc_mujoco.kernels import registered_controllers
from ppc_mujoco.spec.schema import scenario_schema, schema_text

from .conftest import ROOT, SCENARIOS

#: The registered controllers as the messages list them (a new law is one more name here).
REGISTERED = ", ".join(registered_controllers())

MODEL = str(ROOT / "models" / "two_link.xml")
BASE = (SCENARIOS / "paper.yaml").read_text().replace("duration: 20.0", "duration: 2.0").replace("../models/two_link.xml", MODEL)

THREE_JOINTS = (ROOT / "models" / "two_link.xml").read_text().replace(
    '<site name="end_effector"',
    '<body name="link3" pos="0.4 0 0"><joint name="wrist"/>'
    '<geom fromto="0 0 0 0.1 0 0" size="0.01" mass="0.1"/></body>\n<site name="end_effector"',
).replace('<velocity name="elbow_servo" joint="elbow" kv="600"/>',
          '<velocity name="elbow_servo" joint="elbow" kv="600"/><velocity joint="wrist" kv="100"/>')


def edit(*pairs):
    text = BASE
    for old, new in zip(pairs[::2], pairs[1::2]):
        assert old in text, old
        text = text.replace(old, new)
    return text


# (case, scenario text, key, words expected in the message). {tmp} is the test's directory.
CASES = [
    ("yaml_syntax", edit("joints: [shoulder, elbow]", "joints: [shoulder, elbow"), None,
     "YAML syntax error: line 8, column 10: expected ',' or ']'"),
    ("yaml_tab", edit("  k: [1.0, 1.0]", "\tk: [1.0, 1.0]"), None, "YAML syntax error: line 23, column 1: found character '\\t'"),
    ("duplicate_key", edit("duration: 2.0", "duration: 2.0\nduration: 3.0"), None, "duplicate key 'duration' (key 'duration' first given on line 10)"),
    ("empty", "", None, "empty file; expected a mapping of scenario keys"),
    ("not_mapping", "- a\n- b\n", None, "expected a mapping of scenario keys (model, joints, q0, ...), got ['a', 'b']"),
    ("non_string_key", edit("duration: 2.0", "duration: 2.0\n1: x"), "(top level)", "keys must be strings, got 1"),
    ("unknown_key", edit("duration: 2.0", "durration: 2.0"), "durration", "unknown key; did you mean 'duration'?"),
    ("unknown_nested_key", edit("  Delta:", "  delta:"), "bounds.delta", "unknown key; did you mean 'Delta'? (valid here: Delta, rho0, rho_inf, l, lower)"),
    ("unknown_param", edit("  Gamma:", "  Gama:"), "controller.Gama", "did you mean 'Gamma'?"),
    ("missing_key", edit("duration: 2.0", "#"), "duration", "required key is missing"),
    ("string_for_number", edit("q0: [0.135, 1.82]", "q0: [0.135, abc]"), "q0[1]", "expected a number, got 'abc'"),
    ("bool_for_number", edit("duration: 2.0", "duration: yes"), "duration", "expected a number, got true"),
    ("scalar_for_list", edit("  k: [1.0, 1.0]", "  k: 1.0"), "controller.k", "expected a list, got 1.0"),
    ("nan", edit("  radius: 0.1", "  radius: .nan"), "trajectory.radius", "expected a finite number, got nan"),
    ("inf", edit("  Gamma: [30.0, 30.0]", "  Gamma: [30.0, .inf]"), "controller.Gamma[1]", "expected a finite number, got inf"),
    ("q0_length", edit("q0: [0.135, 1.82]", "q0: [0.135, 1.82, 0.0]"), "q0", "expected 2 values (one per joint in joints), got 3"),
    ("delta_length", edit("  Delta: [0.02, 0.01]", "  Delta: [0.02]"), "bounds.Delta", "expected 2 values (one per task axis ['x', 'y']), got 1"),
    ("gamma_length", edit("  Gamma: [30.0, 30.0]", "  Gamma: [30.0]"), "controller.Gamma", "expected 2 values (L1, L2), got 1"),
    ("k_length", edit("  k: [1.0, 1.0]", "  k: [1.0, 1.0, 1.0]"), "controller.k", "expected 2 values (one per task axis), got 3"),
    ("center_length", edit("  center: [0.45, 0.45]", "  center: [0.45]"), "trajectory.center", "expected at least 2 values, got [0.45]"),
    ("k_negative", edit("  k: [1.0, 1.0]", "  k: [1.0, -1.0]"), "controller.k[1]", "expected a number > 0, got -1.0"),
    ("gamma_zero", edit("  Gamma: [30.0, 30.0]", "  Gamma: [0, 30.0]"), "controller.Gamma[0]", "expected a number > 0, got 0"),
    ("delta_zero", edit("  Delta: [0.02, 0.01]", "  Delta: [0.02, 0.0]"), "bounds.Delta[1]", "expected a number > 0, got 0.0"),
    ("timestep_zero", edit("timestep: 0.001 ", "timestep: 0 "), "timestep", "expected a number > 0, got 0"),
    ("duration_negative", edit("duration: 2.0", "duration: -1"), "duration", "expected a number > 0, got -1"),
    ("duration_short", edit("duration: 2.0", "duration: 0.0005"), "duration", "expected at least one control period (0.001 s), got 0.0005 s"),
    ("period_not_multiple", edit("control_period: 0.001", "control_period: 0.0015"), "control_period",
     "expected a whole multiple of timestep (0.001 s), got 0.0015 s (1.5 x timestep)"),
    ("kappa_max_zero", edit("  k: [1.0, 1.0]", "  k: [1.0, 1.0]\n  kappa_max: 0"), "controller.kappa_max", "expected a number > 0, got 0"),
    ("min_det_negative", edit("  k: [1.0, 1.0]", "  k: [1.0, 1.0]\n  min_det: -1"), "controller.min_det", "expected a number >= 0, got -1"),
    ("engine", edit("engine: mujoco", "engine: bullet"), "engine", "expected one of 'mujoco' or 'kinematic', got 'bullet'"),
    ("on_violation", edit("on_violation: continue", "on_violation: abort"), "on_violation", "expected one of 'continue' or 'stop', got 'abort'"),
    ("singular_mode", edit("  k: [1.0, 1.0]", "  k: [1.0, 1.0]\n  singular: ignore"), "controller.singular", "expected one of 'stop' or 'hold', got 'ignore'"),
    ("controller", edit("  name: ppc ", "  name: pcc "), "controller.name", f"unknown controller 'pcc'; did you mean 'ppc'? (registered: {REGISTERED})"),
    ("controller_missing_name", edit("  name: ppc ", "  #"), "controller.name", f"required key is missing (registered controllers: {REGISTERED})"),
    ("trajectory", edit("  name: paper_circle", "  name: spiral"), "trajectory.name", "unknown trajectory 'spiral' (registered: circle, circle3d, paper_circle, point)"),
    ("kinematics", edit("  kinematics: planar_two_link", "  kinematics: planar_2link"), "controller.kinematics",
     "expected one of 'planar_two_link' or 'mjcf', got 'planar_2link'"),
    ("name", edit("name: paper\n", "name: ../paper\n"), "name", "expected a name made of letters, digits, '_', '.' and '-'"),
    ("phi_bounds_order", edit("  phi_hat0: [0.2, 0.2]", "  phi_hat0: [0.2, 0.2]\n  phi_bounds: [[0.1, 0.5], [1.0, 0.3]]"),
     "controller.phi_bounds[0][1]", "expected lower <= upper, got lower 0.5 > upper 0.3"),
    ("phi_hat0_outside", edit("  phi_hat0: [0.2, 0.2]", "  phi_hat0: [0.2, 0.2]\n  phi_bounds: [[0.3, 0.1], [1.0, 1.0]]"),
     "controller.phi_hat0[0]", "expected a value inside phi_bounds [0.3, 1], got 0.2"),
    ("model_missing", edit(MODEL, "nope.xml"), "model", "expected an MJCF file, but {tmp}/nope.xml does not exist"),
    ("model_directory", edit(MODEL, str(ROOT / "models")), "model", "is a directory"),
    ("model_binary", edit(MODEL, "{tmp}/binary.xml"), "model", "cannot read {tmp}/binary.xml: not UTF-8 text"),
    ("model_does_not_compile", edit(MODEL, "{tmp}/broken.xml"), "model",
     "MJCF {tmp}/broken.xml does not compile: Error: unknown transmission target 'zzz'"),
    ("site", edit("site: end_effector", "site: tip"), "site", "no site 'tip' in two_link.xml (sites there: end_effector)"),
    ("joint", edit("joints: [shoulder, elbow]", "joints: [shoulder, elbo]"), "joints[1]",
     "no joint 'elbo' in two_link.xml; did you mean 'elbow'? (joints there: shoulder, elbow)"),
    ("joint_twice", edit("joints: [shoulder, elbow]", "joints: [shoulder, shoulder]"), "joints[1]", "expected each name once, got 'shoulder' again"),
    ("actuator", edit("joints: [shoulder, elbow]", "joints: [shoulder, elbow]\nactuators: [shoulder_servo, elbow_motor]"), "actuators[1]",
     "no actuator 'elbow_motor' in two_link.xml; did you mean 'elbow_servo'?"),
    ("actuator_wrong_joint", edit("joints: [shoulder, elbow]", "joints: [shoulder, elbow]\nactuators: [elbow_servo, shoulder_servo]"),
     "actuators[0]", "expected an actuator on joint 'shoulder', got 'elbow_servo', which drives 'elbow'"),
    ("joint_count", edit(MODEL, "{tmp}/three.xml", "joints: [shoulder, elbow]", "joints: [shoulder, elbow, wrist]",
                         "q0: [0.135, 1.82]", "q0: [0.135, 1.82, 0.0]", "  name: ppc ", "  name: ppc_redundant "),
     "controller.kinematics", "three.xml: planar_two_link needs 2 joints and 2 task axes, got 3 and 2"),
    # the controller against the arm: a square law on a redundant arm, a redundant one on a square arm
    ("controller_square_on_redundant", edit(MODEL, "{tmp}/three.xml", "joints: [shoulder, elbow]", "joints: [shoulder, elbow, wrist]",
                                            "q0: [0.135, 1.82]", "q0: [0.135, 1.82, 0.0]"),
     "controller.name", "'ppc' needs as many joints as task axes (a square Ĵ), got 3 joints for 2 task axes; "
     "for a redundant arm use ppc_redundant"),
    ("constant_gain_on_redundant", edit(MODEL, "{tmp}/three.xml", "joints: [shoulder, elbow]", "joints: [shoulder, elbow, wrist]",
                                        "q0: [0.135, 1.82]", "q0: [0.135, 1.82, 0.0]", "  name: ppc ", "  name: constant_gain ",
                                        "  k: [1.0, 1.0]", "  kappa: [0.825, 0.825]"),
     "controller.name", "'constant_gain' needs as many joints as task axes (a square Ĵ), got 3 joints for 2 task axes; "
     "for a redundant arm use ppc_redundant"),
    ("controller_redundant_on_square", edit("  name: ppc ", "  name: ppc_redundant "), "controller.name",
     "'ppc_redundant' is for redundant arms (more joints than task axes), got 2 joints for 2 task axes; use ppc"),
    ("trajectory_dim", edit("  name: paper_circle", "  name: point\n  position: [0.4, 0.4, 0.0]\n#",
                            "  center: [0.45, 0.45]\n  radius: 0.1\n  rate: 1.0\n  omega: 3.141592653589793", ""),
     "trajectory", "expected a 2-dimensional path (task_axes ['x', 'y']), got 'point' of dimension 3"),
    ("start_outside", edit("  Delta: [0.02, 0.01]", "  Delta: [0.02, 0.001]"), "q0",
     "|e_2(0)| = 0.00159307 m is not inside the bound bounds.Delta[1] = 0.001 m (outside by 0.000593 m)"),
    ("singular_start", edit("  phi_hat0: [0.2, 0.2]", "  phi_hat0: [0.0, 0.2]"), "controller.phi_hat0",
     "expected an estimate for which Ĵ is invertible at q0 = [0.135, 1.82], got phi_hat0 = [0.0, 0.2]"),
]


@pytest.fixture
def cases_dir(tmp_path):
    (tmp_path / "broken.xml").write_text("<mujoco><worldbody><body><joint name='a'/></body></worldbody>"
                                         "<actuator><velocity joint='zzz'/></actuator></mujoco>")
    (tmp_path / "binary.xml").write_bytes(b"\x89PNG\r\n\x1a\n\xff\xfe")
    (tmp_path / "three.xml").write_text(THREE_JOINTS)
    for name, text, _, _ in CASES:
        (tmp_path / f"{name}.yaml").write_text(text.replace("{tmp}", str(tmp_path)))
    return tmp_path


def expected_line(tmp, name, key, words):
    words = words.replace("{tmp}", str(tmp))
    return f"{tmp / (name + '.yaml')}: {key + ': ' if key else ''}", words


@pytest.mark.parametrize("name, text, key, words", CASES, ids=[c[0] for c in CASES])
def test_each_bad_input_one_clear_line_exit_2(cases_dir, capsys, name, text, key, words):
    code = main(["validate", str(cases_dir / f"{name}.yaml")])
    err = capsys.readouterr().err
    assert code == 2
    where, words = expected_line(cases_dir, name, key, words)
    first = err.splitlines()[0]
    assert first.startswith("ppc-mujoco: error: " + where), err
    assert words in first, err


def test_the_real_cli_validates_all_at_once_without_a_traceback(cases_dir):
    exe = shutil.which("ppc-mujoco")
    cmd = [exe] if exe else [sys.executable, "-m", "ppc_mujoco"]
    files = [str(cases_dir / f"{c[0]}.yaml") for c in CASES]
    proc = subprocess.run([*cmd, "validate", *files, str(SCENARIOS / "paper.yaml")], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr + proc.stdout
    assert proc.stderr.count("ppc-mujoco: error: ") == len(CASES)
    for name, _, key, words in CASES:
        where, words = expected_line(cases_dir, name, key, words)
        assert any(line.startswith("ppc-mujoco: error: " + where) and words in line for line in proc.stderr.splitlines()), name
    assert proc.stdout.strip() == (f"{SCENARIOS / 'paper.yaml'}: ok (paper: ppc controller, mujoco engine, 20000 steps of "
                                   "0.001 s, model two_link.xml; 20,000 control steps (20,000 physics steps), about 9.6 MB of "
                                   "output)")


def test_several_problems_one_line_each(tmp_path, capsys):
    path = tmp_path / "many.yaml"
    path.write_text(edit("duration: 2.0", "duration: -2", "  k: [1.0, 1.0]", "  k: [1.0, 0]", "  Delta:", "  Delta_: [1, 1]\n  Delta:"))
    assert main(["validate", str(path)]) == 2
    lines = capsys.readouterr().err.splitlines()
    assert lines == [
        f"ppc-mujoco: error: {path}: duration: expected a number > 0, got -2",
        f"ppc-mujoco: error: {path}: bounds.Delta_: unknown key; did you mean 'Delta'? (valid here: Delta, rho0, rho_inf, l, lower)",
        f"ppc-mujoco: error: {path}: controller.k[1]: expected a number > 0, got 0",
    ]  # each line says what it is, so that a grep for "error:" finds every problem


def test_run_on_bad_input_exits_2_and_writes_nothing(cases_dir, capsys):
    for name in ("period_not_multiple", "start_outside", "model_does_not_compile"):
        assert main(["run", str(cases_dir / f"{name}.yaml"), "--out", str(cases_dir / "out"), "-q"]) == 2
    assert not (cases_dir / "out").exists()
    assert "Traceback" not in capsys.readouterr().err


def test_unwritable_output_is_a_clear_error(tmp_path, capsys):
    (tmp_path / "file").write_text("")
    assert main(["run", str(SCENARIOS / "soft_servo.yaml"), "--out", str(tmp_path / "file" / "sub"), "-q"]) == 4  # cli.EXIT_WRITE_FAILED
    err = capsys.readouterr().err
    assert err.startswith(f"ppc-mujoco: error: cannot write {tmp_path / 'file' / 'sub'}") and "Traceback" not in err


# -- the JSON Schema ----------------------------------------------------------------------

SCHEMA_FILE = SCENARIOS / "scenario.schema.json"


def test_committed_schema_is_up_to_date():
    assert SCHEMA_FILE.read_text() == schema_text(), "regenerate: ppc-mujoco schema -o scenarios/scenario.schema.json"


def test_schema_command_prints_it(capsys):
    assert main(["schema"]) == 0
    assert json.loads(capsys.readouterr().out) == scenario_schema()


@pytest.fixture(scope="module")
def validator():
    schema = json.loads(SCHEMA_FILE.read_text())
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


@pytest.mark.parametrize("path", sorted(SCENARIOS.glob("*.yaml")), ids=lambda p: p.name)
def test_shipped_scenarios_validate_against_the_schema(validator, path):
    errors = list(validator.iter_errors(yaml.safe_load(path.read_text())))
    assert not errors, [e.message for e in errors]


@pytest.mark.parametrize("name", ["unknown_key", "k_negative", "engine", "unknown_param", "controller", "delta_zero", "string_for_number"])
def test_schema_rejects_what_the_loader_rejects(validator, name):
    text = next(c[1] for c in CASES if c[0] == name)
    assert not validator.is_valid(yaml.safe_load(text))


def test_schema_offers_each_controllers_parameters_by_name(validator):
    ctrl = scenario_schema()["properties"]["controller"]
    assert ctrl["properties"]["name"]["enum"] == registered_controllers()
    defs = scenario_schema()["$defs"]
    assert "kappa" in defs["controller_constant_gain"]["properties"] and "k" in defs["controller_ppc"]["properties"]
    data = yaml.safe_load((SCENARIOS / "paper.yaml").read_text())
    data["controller"]["kappa"] = [1.0, 1.0]  # a constant_gain parameter on a ppc block
    assert not validator.is_valid(data)
