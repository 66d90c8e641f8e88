from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios"


@pytest.fixture(scope="session")
def root() -> Path:
    return ROOT


def short_scenario_text(duration: float = 2.0, **replace: str) -> str:
    """The paper scenario's text with a shorter duration (and other line replacements)."""
    text = (SCENARIOS / "paper.yaml").read_text()
    text = text.replace("duration: 20.0", f"duration: {duration}")
    for old, new in replace.items():
        assert old in text, old
        text = text.replace(old, new)
    return text


@pytest.fixture
def short_scenario(tmp_path: Path):
    """Write a short copy of the paper scenario next to a copy of the model; return its path."""

    def make(duration: float = 2.0, name: str = "short", **replace: str) -> Path:
        text = short_scenario_text(duration, **replace).replace("name: paper\n", f"name: {name}\n", 1)
        text = text.replace("model: ../models/two_link.xml", f"model: {ROOT / 'models' / 'two_link.xml'}")
        path = tmp_path / f"{name}.yaml"
        path.write_text(text)
        return path

    return make


def read_generic(path):
    """Every step and event of a finished MCAP through the seeking reader and the standard
    ROS 2 decoder (``mcap-ros2-support``), plus the metadata: ``(steps, events, meta)`` with
    ``steps`` a list of ``(log_time, decoded)``."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    from ppc_mujoco.sinks.mcap import EVENT_TOPIC, STEP_TOPIC

    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        steps = [(m.log_time, d) for _, _, m, d in reader.iter_decoded_messages(topics=[STEP_TOPIC])]
        events = [d for _, _, _, d in reader.iter_decoded_messages(topics=[EVENT_TOPIC])]
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    return steps, events, meta
