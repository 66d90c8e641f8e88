"""MuJoCo's C functions for compiled code: ``mj_step1``, ``mj_step2``, ``mj_step``,
``mj_kinematics``, ``mj_mulM``, ``mj_setState`` and ``mj_getState`` of the ``libmujoco`` that ships in
the ``mujoco`` wheel, called on raw ``MjModel`` / ``MjData`` addresses (``_address``).

In compiled code each is a direct call of the library's symbol (``ExternalFunction``,
resolved by name when the code is linked, so the code can be cached across processes);
called from Python (or with ``NUMBA_DISABLE_JIT=1``) the same functions go through
``ctypes``. Both paths call the same C code on the same memory.

``stage_timers_off()`` switches off, while the engine steps, the per-stage timers that the
``mujoco`` Python bindings install at import (``mjcb_time``, a clock read at the start and
end of each of some fifteen stages of every step, for ``MjData.timer``): on the paper's
two-link arm they were about half of MuJoCo's own step (``benchmarks/README.md``).
"""

from __future__ import annotations

import contextlib
import ctypes
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import llvmlite.binding as llvm
import mujoco
import numpy as np
from numba import types
from numba.extending import overload

__all__ = ["LIBRARY", "mj_step1", "mj_step2", "mj_kinematics", "mul_inertia", "set_state", "get_state",
           "stage_timers_off"]


def _library() -> Path:
    found = sorted(Path(mujoco.__file__).parent.glob("libmujoco.so*")) + sorted(Path(mujoco.__file__).parent.glob("libmujoco*.dylib"))
    if not found:
        raise ImportError(f"no libmujoco shared library next to {mujoco.__file__}")
    return found[0]


LIBRARY = _library()
llvm.load_library_permanently(str(LIBRARY))
_LIB = ctypes.CDLL(str(LIBRARY))


def _ctypes(name: str, *args: Any) -> Any:
    fn = getattr(_LIB, name)
    fn.argtypes = list(args)
    fn.restype = None
    return fn


_P = ctypes.c_void_p
#: MuJoCo's global timer callback (``mjcb_time``); NULL: no stage is timed.
_MJCB_TIME = ctypes.c_void_p.in_dll(_LIB, "mjcb_time")
_timers_lock = threading.Lock()
_timers_users = 0
_timers_saved: int | None = None


@contextlib.contextmanager
def stage_timers_off() -> Iterator[None]:
    """MuJoCo's ``mjcb_time`` set to NULL inside (``MjData.timer`` stays as it was; the physics
    is the same to the bit: the timers only measure), and put back when the last of the
    threads inside leaves, unless a callback was set meanwhile (``mujoco.set_mjcb_time``: it
    is kept). It is one global of the library: MuJoCo stepped elsewhere in the process
    meanwhile is not timed either."""
    global _timers_users, _timers_saved
    with _timers_lock:
        if _timers_users == 0:
            _timers_saved = _MJCB_TIME.value
            _MJCB_TIME.value = None
        _timers_users += 1
    try:
        yield
    finally:
        with _timers_lock:
            _timers_users -= 1
            if _timers_users == 0 and _MJCB_TIME.value is None:  # not one the user set meanwhile
                _MJCB_TIME.value = _timers_saved

_c_step1 = _ctypes("mj_step1", _P, _P)
_c_step2 = _ctypes("mj_step2", _P, _P)
_c_kinematics = _ctypes("mj_kinematics", _P, _P)
_c_set_state = _ctypes("mj_setState", _P, _P, _P, ctypes.c_int)
_c_get_state = _ctypes("mj_getState", _P, _P, _P, ctypes.c_int)
_c_mul_m = _ctypes("mj_mulM", _P, _P, _P, _P)

_two = types.void(types.intp, types.intp)
_x_step1 = types.ExternalFunction("mj_step1", _two)
_x_step2 = types.ExternalFunction("mj_step2", _two)
_x_kinematics = types.ExternalFunction("mj_kinematics", _two)
_state_sig = types.void(types.intp, types.intp, types.intp, types.intc)
_x_set_state = types.ExternalFunction("mj_setState", _state_sig)
_x_get_state = types.ExternalFunction("mj_getState", _state_sig)
_x_mul_m = types.ExternalFunction("mj_mulM", types.void(types.intp, types.intp, types.intp, types.intp))


def mj_step1(model: int, data: int) -> None:
    """Positions and velocities at t (and their sensors) of the ``MjData`` at ``data``."""
    _c_step1(int(model), int(data))


def mj_step2(model: int, data: int) -> None:
    """Actuation, acceleration and integration: the rest of ``mj_step``."""
    _c_step2(int(model), int(data))


def mj_kinematics(model: int, data: int) -> None:
    """Body and site poses at the data's ``qpos``."""
    _c_kinematics(int(model), int(data))


def mul_inertia(model: int, data: int, res: np.ndarray, vec: np.ndarray) -> None:
    """``res (nv,) = M vec`` with the joint-space inertia ``M`` the data holds (``mj_mulM``;
    after ``mj_step1``: ``M`` at the step's positions, which ``mj_step2`` leaves unchanged)."""
    _c_mul_m(int(model), int(data), res.ctypes.data, vec.ctypes.data)


def set_state(model: int, data: int, row: np.ndarray, spec: int) -> None:
    """Load the state ``row`` (float64, ``mj_stateSize(spec)``) into the data."""
    _c_set_state(int(model), int(data), row.ctypes.data, int(spec))


def get_state(model: int, data: int, row: np.ndarray, spec: int) -> None:
    """Save the data's state into ``row``."""
    _c_get_state(int(model), int(data), row.ctypes.data, int(spec))


# numba requires a typing function and its implementation to have the same signature, annotations
# included: the overloads below are left unannotated (hence the type: ignore).
@overload(mj_step1)
def _ol_step1(model, data):  # type: ignore[no-untyped-def]
    return lambda model, data: _x_step1(model, data)


@overload(mj_step2)
def _ol_step2(model, data):  # type: ignore[no-untyped-def]
    return lambda model, data: _x_step2(model, data)


@overload(mj_kinematics)
def _ol_kinematics(model, data):  # type: ignore[no-untyped-def]
    return lambda model, data: _x_kinematics(model, data)


@overload(mul_inertia)
def _ol_mul_inertia(model, data, res, vec):  # type: ignore[no-untyped-def]
    return lambda model, data, res, vec: _x_mul_m(model, data, res.ctypes.data, vec.ctypes.data)


@overload(set_state)
def _ol_set_state(model, data, row, spec):  # type: ignore[no-untyped-def]
    return lambda model, data, row, spec: _x_set_state(model, data, row.ctypes.data, spec)


@overload(get_state)
def _ol_get_state(model, data, row, spec):  # type: ignore[no-untyped-def]
    return lambda model, data, row, spec: _x_get_state(model, data, row.ctypes.data, spec)
