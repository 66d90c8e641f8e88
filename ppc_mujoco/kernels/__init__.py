"""Controllers: each one's step, composed from ``ppc_mujoco.maths`` (the only place a law is
composed), and the registry of controllers by name. Every module of this package is imported
here, so a controller's file registers it (``@register_controller``) without being named."""

import importlib
import pkgutil

from .base import (
    ENTRY_POINT_GROUP,
    Controller,
    ControllerParams,
    Dims,
    Observation,
    Output,
    Work,
    controller_files,
    controller_lyapunov,
    controller_step,
    get_controller_class,
    new_work,
    register_controller,
    registered_controllers,
)
from .bechlioulis_rovithakis import BechlioulisRovithakis
from .constant_gain import ConstantGain
from .funnel_controller import FunnelController
from .ppc import PPC
from .ppc_redundant import RedundantPPC

for _module in pkgutil.iter_modules(__path__):
    importlib.import_module(f"{__name__}.{_module.name}")

__all__ = [
    "ENTRY_POINT_GROUP", "Controller", "ControllerParams", "Dims", "Observation", "Output", "Work", "new_work",
    "controller_step", "controller_lyapunov", "controller_files", "get_controller_class", "register_controller", "registered_controllers",
    "PPC", "ConstantGain", "RedundantPPC", "BechlioulisRovithakis", "FunnelController",
]
