"""``python -m ppc_mujoco ARGS``: the ``ppc-mujoco`` command."""

from .entry import entry

entry()
