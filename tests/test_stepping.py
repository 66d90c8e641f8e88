"""How the engine calls MuJoCo and its compiled loop: MuJoCo's stage timers off while it steps
(and as they were after), the loop called through its compiled entry point, not numba's
dispatcher (the same steps either way)."""

import dataclasses
import threading

import mujoco
import numpy as np
import pytest

from ppc_mujoco.simulation.engine import Batch, simulate
from ppc_mujoco.simulation.loop import compiled_for, loop_function, ready_loop
from ppc_mujoco.simulation.natives import stage_timers_off
from ppc_mujoco.simulation.prepare import prepare
from ppc_mujoco.spec.scenario import load_scenario

from .conftest import ROOT, SCENARIOS

STEP = int(mujoco.mjtTimer.mjTIMER_STEP)


def _timed(model: mujoco.MjModel, data: mujoco.MjData) -> bool:
    """Whether MuJoCo's timers measured 3 ``mj_step`` (its count goes on either way)."""
    before = float(data.timer[STEP].duration)
    for _ in range(3):
        mujoco.mj_step(model, data)
    return float(data.timer[STEP].duration) > before


@pytest.fixture(scope="module")
def arm():
    model = mujoco.MjModel.from_xml_path(str(ROOT / "models" / "two_link.xml"))
    return model, mujoco.MjData(model)


def test_stage_timers_are_off_inside_and_as_they_were_after(arm):
    model, data = arm
    assert _timed(model, data)  # the bindings time every step
    with stage_timers_off():
        assert not _timed(model, data)
        with stage_timers_off():  # nested, or another thread's run
            assert not _timed(model, data)
        assert not _timed(model, data)  # still inside the outer one
    assert _timed(model, data)


def test_timers_stay_off_until_the_last_thread_leaves(arm):
    model, data = arm
    entered, release = threading.Event(), threading.Event()

    def other() -> None:
        with stage_timers_off():
            entered.set()
            release.wait(10)

    thread = threading.Thread(target=other)
    thread.start()
    entered.wait(10)
    with stage_timers_off():
        pass
    assert not _timed(model, data)  # the other thread is still inside
    release.set()
    thread.join()
    assert _timed(model, data)


def test_a_run_puts_the_timers_back(arm):
    model, data = arm
    s = load_scenario(SCENARIOS / "paper.yaml")
    simulate(dataclasses.replace(s, duration=0.05), keep_log=False)
    assert _timed(model, data)


def test_the_compiled_entry_point_steps_as_the_dispatcher_does():
    s = load_scenario(SCENARIOS / "paper.yaml")
    batches = [Batch([prepare(s)], recorded=[0]) for _ in range(2)]
    for batch in batches:
        ready_loop(batch._arguments(0, 0, 0))
    direct = compiled_for(batches[0]._arguments(0, 0, 0))
    function = loop_function()
    if hasattr(function, "overloads"):  # compiled: not the dispatcher, which types every argument at every call
        assert direct is not function
    direct(*batches[0]._arguments(0, 0, 500))
    function(*batches[1]._arguments(0, 0, 500))
    assert batches[0].progress.k_next[0] == batches[1].progress.k_next[0] == 500
    np.testing.assert_array_equal(batches[0].record.rows[0, :500], batches[1].record.rows[0, :500])
    np.testing.assert_array_equal(batches[0].plant.state, batches[1].plant.state)


def test_a_timer_installed_during_a_run_is_kept(arm):
    model, data = arm
    calls = []

    def users_clock() -> float:
        calls.append(1)
        return 0.0

    try:
        with stage_timers_off():
            mujoco.set_mjcb_time(users_clock)  # e.g. by another thread of the user's while a run steps
        mujoco.mj_step(model, data)
        assert calls  # theirs, not the bindings' default put back over it
    finally:
        mujoco.set_mjcb_time(None)
    assert _timed(model, data)
