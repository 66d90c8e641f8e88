"""A scenario whose arm is in a package the user has not installed (``model: package:NAME/...``):
one line naming the file, the key and what to install, before anything is run or written; the
shipped robot arms' packages are one optional-dependency group, ``ppc-mujoco[arms]``."""

import tomllib

import pytest
import yaml

from ppc_mujoco.cli import main
from ppc_mujoco.errors import ScenarioError
from ppc_mujoco.spec import scenario as scenario_module
from ppc_mujoco.spec.scenario import PACKAGE_PREFIX, load_scenario, loads_scenario, model_package
from ppc_mujoco.spec.shipped import ARMS_EXTRA, extra_packages

from .conftest import ROOT, SCENARIOS


def _package_models() -> dict[str, str]:
    """Each shipped scenario naming its model by ``package:``, with that package."""
    found = {}
    for path in sorted(SCENARIOS.glob("*.yaml")):
        model = (yaml.safe_load(path.read_text()) or {}).get("model", "")
        if isinstance(model, str) and model.startswith(PACKAGE_PREFIX):
            found[path.stem] = model_package(model)
    return found


def test_the_arms_extra_installs_every_package_a_shipped_scenario_loads_its_arm_from():
    extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"]
    listed = {req.split(">")[0].split("=")[0].strip().lower().replace("-", "_") for req in extras[ARMS_EXTRA]}
    used = set(_package_models().values())
    assert used == {"robosuite", "dm_control", "gymnasium"}, used
    assert listed == used
    # the installed metadata (what the message reads) says the same as pyproject
    assert extra_packages(ARMS_EXTRA) == used


def test_a_model_in_a_package_that_is_not_installed_is_one_line_naming_file_key_and_what_to_install(tmp_path, capsys):
    text = (SCENARIOS / "reacher.yaml").read_text()
    model = yaml.safe_load(text)["model"]
    path = tmp_path / "mine.yaml"
    path.write_text(text.replace(model, PACKAGE_PREFIX + "no_such_package_of_arms/assets/arm.xml"))
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"ppc-mujoco: error: {path}: model: the model is in the package 'no_such_package_of_arms', "
                   "which is not installed: pip install no_such_package_of_arms"]
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("name", sorted(_package_models()))
def test_a_shipped_robot_arm_without_its_package_names_the_package_and_the_arms_extra(name, monkeypatch):
    monkeypatch.setattr(scenario_module, "_find", lambda package: None)  # as in a user's install without it: no such module
    with pytest.raises(ScenarioError) as caught:
        load_scenario(SCENARIOS / f"{name}.yaml")
    package = _package_models()[name]
    assert caught.value.key == "model"
    assert str(caught.value) == (f"{SCENARIOS / f'{name}.yaml'}: model: the model is in the package {package!r}, which is "
                                 f"not installed: pip install {package} (the shipped robot arms' packages: "
                                 "pip install 'ppc-mujoco[arms]')")


@pytest.mark.parametrize("model, says", [
    ("package:", "with NAME an installed Python package's name, got 'package:'"),
    ("package:/x.xml", "with NAME an installed Python package's name, got 'package:/x.xml'"),
    ("package:a.b/x.xml", "with NAME an installed Python package's name, got 'package:a.b/x.xml'"),
    ("package:../x.xml", "with NAME an installed Python package's name, got 'package:../x.xml'"),
    ("package: robosuite/x.xml", "with NAME an installed Python package's name, got 'package: robosuite/x.xml'"),
    ("package:os/x.xml", "with NAME a package (a folder of files), but 'os' is a single module"),
])
def test_a_package_model_that_names_no_package_says_what_the_form_is_not_what_to_install(model, says, tmp_path):
    text = (SCENARIOS / "reacher.yaml").read_text()
    with pytest.raises(ScenarioError) as caught:
        loads_scenario(text.replace(yaml.safe_load(text)["model"], f'"{model}"'), path=tmp_path / "mine.yaml")
    assert caught.value.key == "model" and says in str(caught.value) and "pip install" not in str(caught.value)
