"""What other tools read: the ROS 2 message files of the two channels (the same text as the
MCAP schemas, which the committed recordings carry), the Foxglove layout (every path a field
of the step message), and the package's LICENSE, CHANGELOG and CITATION.cff."""

from __future__ import annotations

import json
import re
import subprocess
import tomllib

import pytest
import yaml
from mcap_ros2._dynamic import generate_dynamic

from ppc_mujoco.simulation.record import STEP_FIELDS
from ppc_mujoco.sinks.mcap import (
    CONTRACT_VERSION,
    EVENT_SCHEMA,
    EVENT_SCHEMA_NAME,
    EVENT_TOPIC,
    STEP_SCHEMA,
    STEP_SCHEMA_NAME,
    STEP_TOPIC,
    read_recording,
)

from .conftest import ROOT

MSG = ROOT / "ros2" / "ppc_mujoco" / "msg"
LAYOUT = ROOT / "foxglove" / "ppc_paper_layout.json"


def test_ros2_msg_files_are_the_mcap_schemas():
    assert (MSG / "Step.msg").read_text() == STEP_SCHEMA, "regenerate: ppc-mujoco schema --ros2 ros2/ppc_mujoco/msg"
    assert (MSG / "Event.msg").read_text() == EVENT_SCHEMA, "regenerate: ppc-mujoco schema --ros2 ros2/ppc_mujoco/msg"
    # the schema names are package/msg/Name, as a ROS 2 interface package ppc_mujoco builds them
    assert STEP_SCHEMA_NAME == "ppc_mujoco/msg/Step" and EVENT_SCHEMA_NAME == "ppc_mujoco/msg/Event"
    package = (ROOT / "ros2" / "ppc_mujoco" / "package.xml").read_text()
    assert "<name>ppc_mujoco</name>" in package and "rosidl_interface_packages" in package
    cmake = (ROOT / "ros2" / "ppc_mujoco" / "CMakeLists.txt").read_text()
    assert '"msg/Step.msg"' in cmake and '"msg/Event.msg"' in cmake


@pytest.mark.parametrize("name", ["Step.msg", "Event.msg"])
def test_ros2_msg_files_parse_and_follow_the_ros2_naming_rules(name):
    text = (MSG / name).read_text()
    fields = [line.split("#")[0].split() for line in text.splitlines() if line.split("#")[0].strip()]
    assert fields and all(len(f) == 2 for f in fields)
    for kind, field in fields:
        assert re.fullmatch(r"[a-z][a-z0-9_]*", field) and "__" not in field and not field.endswith("_"), field
        assert kind in ("float64", "float64[]", "string")
    generate_dynamic(f"ppc_mujoco/msg/{name[:-4]}", text)  # the ROS 2 parser Foxglove and mcap use


def test_committed_recordings_carry_the_msg_files(tmp_path):
    files = subprocess.run(["git", "ls-files", "recordings/*.mcap"], cwd=ROOT, capture_output=True, text=True).stdout.split()
    for path in files or ["recordings/paper.mcap"]:
        rec = read_recording(ROOT / path)
        assert rec.schemas[STEP_TOPIC] == (STEP_SCHEMA_NAME, (MSG / "Step.msg").read_text())
        assert rec.schemas[EVENT_TOPIC] == (EVENT_SCHEMA_NAME, (MSG / "Event.msg").read_text())


def test_foxglove_layout_names_fields_of_the_step_message():
    doc = json.loads(LAYOUT.read_text())
    assert set(doc) >= {"configById", "layout", "globalVariables", "userNodes"}
    widths = {f.name: f.size for f in STEP_FIELDS}
    paths = []
    for cfg in doc["configById"].values():
        paths += [p["value"] for p in cfg.get("paths", [])]
        if "xAxisPath" in cfg:
            paths.append(cfg["xAxisPath"]["value"])
        if "topicPath" in cfg:
            assert cfg["topicPath"] == EVENT_TOPIC
    assert len(paths) >= 10
    for path in paths:
        m = re.fullmatch(rf"{re.escape(STEP_TOPIC)}\.([a-z_]+)(\[(\d)\])?(\.@negative)?", path)
        assert m, path
        field, index = m.group(1), m.group(3)
        assert field in widths, path
        assert (index is None) == (widths[field] == "1"), path

    def leaves(node):
        return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(node["second"])

    assert sorted(leaves(doc["layout"])) == sorted(doc["configById"])


def test_license_changelog_and_citation():
    license_text = (ROOT / "LICENSE").read_text()
    assert license_text.startswith("MIT License") and "Permission is hereby granted, free of charge" in license_text
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    # an SPDX expression: setuptools deprecates the table form ({text = ...}) and stops building
    # it after 2027-02-18, which a fresh machine's build would then refuse
    assert project["license"] == "MIT" and project["license-files"] == ["LICENSE"]
    changelog = (ROOT / "CHANGELOG.md").read_text()
    assert "## Unreleased" in changelog
    for v in range(1, int(CONTRACT_VERSION) + 1):
        assert f"contract version {v}" in changelog.lower(), v
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text())
    assert cff["cff-version"].startswith("1.2") and cff["type"] == "software" and cff["license"] == "MIT"
    ref = cff["preferred-citation"]
    assert ref["type"] in ("article", "unpublished") and "Lyapunov-Based Adaptive Control" in ref["title"]
    assert {a["family-names"] for a in ref["authors"]} >= {"Razmgiri", "Selim", "Tatlicioglu"}
