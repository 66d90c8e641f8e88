"""The MCAP data contract, read back with the standard decoder (mcap-ros2-support)."""

import json

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2._dynamic import serialize_dynamic
from mcap_ros2.decoder import DecoderFactory

from ppc_mujoco.simulation.engine import simulate
from ppc_mujoco.simulation.record import STEP_FIELDS, STEP_NAMES
from ppc_mujoco.sinks.mcap import (
    CONTRACT_VERSION,
    EVENT_TOPIC,
    METADATA_NAME,
    STEP_SCHEMA,
    STEP_SCHEMA_NAME,
    STEP_TOPIC,
    McapSink,
    decode_steps,
    encode_steps,
)
from ppc_mujoco.spec.scenario import load_scenario


def random_columns(n_rows, n=2, m=2, p=2, seed=0):
    rng = np.random.default_rng(seed)
    widths = {"q": n, "qdot": n, "x": m, "x_d": m, "xdot_d": m, "e": m, "delta": m, "kappa": m, "u": n, "phi_hat": p, "tau_servo": n, "tau_acting": n, "q_true": n, "x_true": m, "e_true": m}
    cols = {f: rng.normal(size=(n_rows, w)) for f, w in widths.items()}
    cols["t"] = rng.uniform(size=n_rows)
    cols["lyapunov"] = rng.uniform(size=n_rows)
    return cols


@pytest.mark.parametrize("sizes", [(2, 2, 2), (3, 3, 5), (1, 1, 0), (7, 3, 4)])
def test_bulk_encoder_matches_reference_encoder_byte_for_byte(sizes):
    n, m, p = sizes
    cols = random_columns(5, n, m, p)
    encode = serialize_dynamic(STEP_SCHEMA_NAME, STEP_SCHEMA)[STEP_SCHEMA_NAME]
    bulk = encode_steps(cols)
    for i in range(5):
        ref = encode({f: (float(cols[f][i]) if cols[f].ndim == 1 else cols[f][i].tolist()) for f in STEP_NAMES})
        assert bulk[i].tobytes() == ref
    back = decode_steps([row.tobytes() for row in bulk])
    for f in STEP_NAMES:
        np.testing.assert_array_equal(back[f], cols[f])


def test_step_schema_is_generated_from_the_field_table():
    """One line per field of ``simulation.record.STEP_FIELDS``, in order, typed by its size, with
    its unit; the standard decoder reads exactly those fields."""
    lines = [line for line in STEP_SCHEMA.splitlines() if line.strip() and not line.startswith("#")]
    assert [tuple(line.split("#")[0].split()) for line in lines] == [
        ("float64" if f.size == "1" else "float64[]", f.name) for f in STEP_FIELDS]
    for line, f in zip(lines, STEP_FIELDS):
        assert f.doc in line and (line.endswith(f"[{f.unit}]") if f.unit else not line.endswith("]")), line
    from mcap_ros2._dynamic import generate_dynamic

    cols = random_columns(1)
    decoded = generate_dynamic(STEP_SCHEMA_NAME, STEP_SCHEMA)[STEP_SCHEMA_NAME](encode_steps(cols)[0].tobytes())
    assert tuple(decoded.__slots__) == STEP_NAMES


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    out = tmp_path_factory.mktemp("rec")
    from .conftest import SCENARIOS

    scenario = load_scenario(SCENARIOS / "paper_constant_gain.yaml")
    import dataclasses

    scenario = dataclasses.replace(scenario, duration=3.0)
    result = simulate(scenario, sinks=[McapSink(out / "a.mcap")])
    again = simulate(scenario, sinks=[McapSink(out / "b.mcap")])
    return result, out / "a.mcap", out / "b.mcap", again


def test_generic_reader_gets_every_step_and_field(recorded):
    result, path, _, _ = recorded
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        msgs = list(reader.iter_decoded_messages(topics=[STEP_TOPIC]))
    log = result.log
    assert len(msgs) == log.count == 3000
    for i in (0, 1, 1234, 2999):
        schema, channel, message, decoded = msgs[i]
        assert schema.encoding == "ros2msg" and channel.message_encoding == "cdr"
        assert message.log_time == round(log.t[i] * 1e9)
        for f in STEP_NAMES:
            np.testing.assert_array_equal(np.asarray(getattr(decoded, f)), getattr(log, f)[i])
    times = [m[2].log_time for m in msgs]
    assert times == sorted(times) and len(set(times)) == len(times)


def test_events_metadata_and_attachments(recorded):
    result, path, _, _ = recorded
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        events = [d for _, _, _, d in reader.iter_decoded_messages(topics=[EVENT_TOPIC])]
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        attachments = {a.name: a for a in reader.iter_attachments()}
    assert [e.kind for e in events] == [e.kind for e in result.events]
    assert events[0].kind == "bound_crossed" and events[0].t == pytest.approx(result.events[0].t)
    info = meta[METADATA_NAME]
    import mujoco

    assert info["mujoco_version"] == mujoco.__version__
    assert info["contract_version"] == CONTRACT_VERSION == "5"
    assert info["record_every"] == "1"
    assert info["engine"] == "mujoco" and info["scenario_name"] == "paper_constant_gain"
    # contract 4: the model's options in force (none overridden here: no options_overridden, no model_notes)
    assert json.loads(info["model_options"]) == {"timestep": 0.001, "integrator": "implicitfast", "gravity": [0.0, 0.0, -9.81],
                                                 "contacts": False}
    assert "options_overridden" not in info and "model_notes" not in info
    assert info["scenario_attachment"] in attachments and info["model_attachment"] in attachments
    assert attachments[info["model_attachment"]].data.startswith(b"<!--") or b"<mujoco" in attachments[info["model_attachment"]].data
    assert b"constant_gain" in attachments[info["scenario_attachment"]].data
    assert meta["ppc_mujoco.result"]["status"] == "completed"


def test_same_scenario_twice_gives_identical_recordings(recorded):
    _, a, b, _ = recorded
    assert a.read_bytes() == b.read_bytes()


@pytest.mark.parametrize("chunk_size", [1 << 20, 40_000, 1])
def test_bulk_message_writing_gives_the_same_file_as_add_message_per_step(tmp_path, chunk_size):
    """The fast path (records built with NumPy, chunks split where the writer would split
    them) against the plain one: byte for byte, events and several chunks included."""
    import dataclasses

    from .conftest import SCENARIOS

    scenario = dataclasses.replace(load_scenario(SCENARIOS / "paper_constant_gain.yaml"), duration=2.5)
    fast, plain = tmp_path / "fast.mcap", tmp_path / "plain.mcap"
    simulate(scenario, sinks=[McapSink(fast, chunk_size=chunk_size)])
    simulate(scenario, sinks=[McapSink(plain, chunk_size=chunk_size, bulk=False)])
    assert fast.read_bytes() == plain.read_bytes()
    with open(fast, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary.statistics.message_count > 2500 and summary.statistics.chunk_count >= (1 if chunk_size > 1e6 else 3)


@pytest.mark.parametrize("chunk_size", [1 << 20, 300, 1])
def test_bulk_groups_between_single_messages_on_the_same_channels_give_the_same_file(chunk_size):
    """``add_messages`` of two channels' groups, with ``Writer.add_message`` on the same
    channels before and after each (in the same chunk or across chunks, log times out of
    order): byte for byte the file of ``add_message`` per message (the bulk message index
    keeps the single messages' entries in their place)."""
    import io

    from mcap.writer import Writer

    from ppc_mujoco.sinks.mcap_writer import Messages, add_messages

    def write(bulk: bool) -> bytes:
        out = io.BytesIO()
        writer = Writer(out, chunk_size=chunk_size)
        writer.start()
        schema = writer.register_schema("s", "x", b"")
        a, b = writer.register_channel("/a", "x", schema), writer.register_channel("/b", "x", schema)
        rng, seq, t = np.random.default_rng(0), {a: 0, b: 0}, 1000
        for block in range(6):
            writer.add_message(a, t, b"single", t, seq[a])
            seq[a] += 1
            t += 5
            n = 7 + block
            group_a = Messages(a, np.arange(t, t + n), rng.integers(0, 255, (n, 13), dtype=np.uint8), seq[a])
            group_b = Messages(b, np.arange(t, t + n)[::-1].copy(), rng.integers(0, 255, (n, 8), dtype=np.uint8), seq[b])
            seq[a], seq[b] = add_messages(writer, [group_a, group_b], bulk=bulk)
            t += n
            writer.add_message(b, t - 100, b"late", t - 100, seq[b])
            seq[b] += 1
        writer.finish()
        return out.getvalue()

    assert write(True) == write(False)


def test_the_installed_mcap_writer_has_the_private_state_the_bulk_path_uses():
    """The bulk path reaches into ``mcap.writer.Writer``'s private chunk state in one place
    (``sinks.mcap_writer.chunk_internals``). Were an mcap release to rename or reshape it, the
    path would fall back to ``add_message`` per message without a word (the same file, so the
    test above would still pass, but several times slower): this test fails then."""
    import io

    from mcap.writer import Writer

    from ppc_mujoco.sinks.mcap_writer import chunk_internals

    writer = Writer(io.BytesIO(), chunk_size=1 << 20)
    writer.start()
    internals = chunk_internals(writer)
    assert internals is not None, "mcap.writer.Writer no longer has the state sinks/mcap_writer.py uses: update it"
    assert internals.chunk_size == 1 << 20 and internals.builder.num_messages == 0
    assert chunk_internals(Writer(io.BytesIO(), use_chunking=False)) is None  # no chunk: the plain path


def test_the_writer_computes_zlib_s_crc32_faster(tmp_path):
    """``sinks.mcap_writer.fast_crc32`` gives ``mcap.writer`` ISA-L's CRC32 (the sink calls it):
    the same checksums as zlib's (from 0 and from a running value, any length), and a file
    written with it passes the reader's CRC checks. Fails if ``isal`` is missing (the writer
    would then be back on zlib's, the same bytes but slower) or if mcap stops calling
    ``zlib.crc32`` of its module."""
    import dataclasses
    import zlib

    import mcap.writer
    from isal import isal_zlib

    from ppc_mujoco.sinks.mcap_writer import crc32

    from .conftest import SCENARIOS

    rng = np.random.default_rng(5)
    for n in (0, 1, 3, 64, 1000, 1 << 20):
        data = rng.integers(0, 256, n, dtype=np.uint8).tobytes()
        assert crc32(data) == zlib.crc32(data) and crc32(data, 12345) == zlib.crc32(data, 12345)
    path = tmp_path / "run.mcap"
    simulate(dataclasses.replace(load_scenario(SCENARIOS / "paper.yaml"), duration=0.3), sinks=[McapSink(path, chunk_size=20_000)])
    assert mcap.writer.zlib.crc32 is isal_zlib.crc32
    with open(path, "rb") as f:
        assert sum(1 for _ in make_reader(f, validate_crcs=True).iter_messages()) > 1200
