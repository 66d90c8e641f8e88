"""ppc-mujoco: kinematic controllers with a physics engine in the loop."""

__version__ = "0.1.0"
