"""Warnings before a run about where it starts and where it is asked to go: a controlled
joint that starts within a margin of its limit (the joint-limit gradient is steep there), a
trajectory that leaves the arm's reach (the bound would be left for want of arm, not of
control), and a start beyond the joints' limits under the kinematic engine (which has none).
They do not refuse the scenario: ``validate`` and the run's summary list them.
"""

from __future__ import annotations

import mujoco
import numpy as np

from .model import Arm

__all__ = ["LIMIT_MARGIN", "REACH_SAMPLES", "limit_warnings", "reach", "reach_warnings", "kinematic_limits_warning"]

#: A start closer to a joint limit than this share of the joint's range is warned of.
LIMIT_MARGIN = 0.01
#: Trajectory points compared with the arm's reach.
REACH_SAMPLES = 400


def limit_warnings(arm: Arm, q0: np.ndarray) -> list[str]:
    """One sentence per controlled joint that starts within ``LIMIT_MARGIN`` of its range
    from a limit (or outside it)."""
    out = []
    for i, ((lo, hi), q) in enumerate(zip(arm.joint_range(), np.asarray(q0, dtype=float))):
        if not (np.isfinite(lo) and np.isfinite(hi)):
            continue
        name = arm.joint_names[i]
        if not lo <= q <= hi:
            out.append(f"q0[{i}] = {q:.6g} ('{name}') is outside its range [{lo:g}, {hi:g}]: MuJoCo's limit pushes it back "
                       "at the first step, and the kinematic engine ignores the limit")
            continue
        d_lo, d_hi = q - lo, hi - q
        d, side, limit = (d_lo, "lower", lo) if d_lo <= d_hi else (d_hi, "upper", hi)
        if d < LIMIT_MARGIN * (hi - lo):
            out.append(f"q0[{i}] = {q:.6g} ('{name}') starts {d * 1e3:.3g} mrad from its {side} limit {limit:g} "
                       f"(within {LIMIT_MARGIN:.0%} of its range): the joint-limit null space is steep there (bounded "
                       "to the distance to the limit per control period)")
    return out


def reach(arm: Arm) -> tuple[np.ndarray, float] | None:
    """The first controlled joint's anchor ``(3,)`` and the arm's largest reach from it [m]
    (the sum of the distances joint to joint to the end effector); ``None`` when a
    controlled joint is a slide (its reach depends on its range)."""
    model = arm.model
    if any(int(model.jnt_type[j]) != int(mujoco.mjtJoint.mjJNT_HINGE) for j in arm.joint_ids):
        return None
    data = arm.scratch()
    data.qpos[:] = model.qpos0
    mujoco.mj_kinematics(model, data)
    points = np.array([data.xanchor[j] for j in arm.joint_ids] + [data.site_xpos[arm.site_id]])
    return points[0].copy(), float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())


def reach_warnings(arm: Arm, trajectory, duration: float) -> list[str]:
    """One sentence when the trajectory leaves the sphere the arm can reach (projected on
    the task axes: a point farther than the reach there is farther in space too)."""
    found = reach(arm)
    if found is None:
        return []
    centre, radius = found
    t = np.linspace(0.0, duration, REACH_SAMPLES)
    x_d, _ = trajectory.evaluate(t)
    dist = np.linalg.norm(np.asarray(x_d) - centre[arm.task_axes], axis=-1)
    far = np.flatnonzero(dist > radius * (1 + 1e-9))
    if not far.size:
        return []
    i = int(far[0])
    return [f"the trajectory leaves the arm's reach: x_d(t = {t[i]:.3g} s) is {dist[i]:.4g} m from the first joint's "
            f"anchor, the arm reaches at most {radius:.4g} m ({far.size / len(t):.0%} of the run is out of reach); "
            "the bound will be left for want of arm"]


def kinematic_limits_warning(arm: Arm) -> list[str]:
    """Under the kinematic engine (``q̇ = u`` exactly) the MJCF's joint limits do not act:
    one sentence naming the limited controlled joints."""
    limited = [name for name, (lo, hi) in zip(arm.joint_names, arm.joint_range()) if np.isfinite(lo) or np.isfinite(hi)]
    if not limited:
        return []
    return [f"the kinematic engine does not enforce joint limits: {', '.join(repr(n) for n in limited)} may leave their "
            "ranges, where the mujoco engine would stop them"]
