"""The MJCF arm: the compiled model, its kinematic chain, the scenario's physics overrides."""
