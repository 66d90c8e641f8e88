"""Controllers: the interface, the registry, and the paper's two laws."""

from .base import (
    ENTRY_POINT_GROUP,
    ControlContext,
    Controller,
    ControllerParams,
    get_controller_class,
    register_controller,
    registered_controllers,
)
from .constant_gain import ConstantGainController
from .ppc import PPCController
from .ppc_redundant import RedundantPPCController

__all__ = [
    "ENTRY_POINT_GROUP",
    "ControlContext",
    "Controller",
    "ControllerParams",
    "ConstantGainController",
    "PPCController",
    "RedundantPPCController",
    "get_controller_class",
    "register_controller",
    "registered_controllers",
]
