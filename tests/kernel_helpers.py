"""Calling a controller's compiled step and V from a test, on one observation.

The engine's loop calls ``Controller.step(par, st, b, k, t, obs, work, out, ev)`` for a
batch of runs; here the batch is one run (``b = 0``) and the observation is made by hand,
so that a test can check the law against the paper's algebra at any state it likes."""

from __future__ import annotations

import numpy as np

from ppc_mujoco.kernels import Dims, Observation, Output, new_work
from ppc_mujoco.kernels.events import new_event_buffer


def vec(values) -> np.ndarray:
    return np.ascontiguousarray(values, dtype=float).reshape(-1)


def observation(*, q, e, xdot_d, upper, lower=None, log_rate=None, steady_upper=None, steady_lower=None, x=None, x_d=None,
                e_true=None, period=1e-3) -> Observation:
    """An ``Observation``; defaults: constant symmetric bounds (``lower = upper``, ``log_rate = 0``,
    steady values equal to the bounds), ``x_d = x + e`` about ``x = 0``, ``e_true = e``, the
    control period ``period`` [s]."""
    e = vec(e)
    upper = vec(upper)
    lower = upper.copy() if lower is None else vec(lower)
    x = np.zeros_like(e) if x is None else vec(x)
    return Observation(
        q=vec(q), x=x, x_d=x + e if x_d is None else vec(x_d), xdot_d=vec(xdot_d), e=e,
        e_true=e.copy() if e_true is None else vec(e_true), upper=upper, lower=lower,
        log_rate=np.zeros_like(e) if log_rate is None else vec(log_rate),
        steady_upper=upper.copy() if steady_upper is None else vec(steady_upper),
        steady_lower=lower.copy() if steady_lower is None else vec(steady_lower),
        period=vec([period]),
    )


class OneRun:
    """A controller class with the parameters of one run, packed as the engine packs them."""

    def __init__(self, cls, params, *, chain, n: int, m: int, p: int, period: float = 1e-3, param_names=(), joint_range=None):
        self.cls = cls
        self.dims = Dims(n=n, m=m, p=p, period=period, param_names=tuple(param_names), chain=chain, joint_range=joint_range)
        cls.check(params, self.dims)
        self.par, self.st = cls.pack([params], [self.dims])
        self.work = new_work(chain, n, m, p)
        self.out = Output(np.zeros(n), np.zeros(m), np.zeros(p), np.zeros(n))
        self.events = new_event_buffer(1, 64)

    @property
    def phi_hat(self) -> np.ndarray:
        """The estimate the next step uses (a view: assign into it to set the state)."""
        return self.st.phi_hat[0]

    def step(self, obs: Observation, k: int = 0, t: float = 0.0) -> int:
        """One step: 0 and the command in ``out.u`` (``out.kappa``, ``out.phi_used``), or 1 (stop)."""
        return int(self.cls.step(self.par, self.st, 0, k, t, obs, self.work, self.out, self.events))

    def lyapunov(self, obs: Observation, phi_used, phi_true) -> float:
        """The controller's V at ``obs.e_true`` with the estimate ``phi_used``."""
        out = Output(self.out.u.copy(), self.out.kappa.copy(), vec(phi_used), self.out.u_feedforward.copy())
        return float(self.cls.lyapunov(self.par, self.st, 0, obs, out, vec(phi_true)))
