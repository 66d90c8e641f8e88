"""Strict number types for the parameter models of scenario files (pydantic).

Integers are accepted where a float is expected; booleans, strings, NaN and infinity are not.
"""

from __future__ import annotations

from typing import Annotated

from pydantic import AllowInfNan, Field, Strict

__all__ = ["Real", "PositiveReal", "NonNegativeReal", "MAX_COUNT", "MAX_SUBSTEPS"]

#: The largest count a run takes (its control steps, ``output.every``): the loop counts in
#: int64 and computes the times k T in float64, where whole numbers are exact up to 2^53.
MAX_COUNT = 2**53
#: The most physics steps per control step (``control_period / timestep``).
MAX_SUBSTEPS = 10**6

#: A finite float; integers are accepted, booleans and strings are not.
Real = Annotated[float, Strict(), AllowInfNan(False)]
#: A finite float > 0.
PositiveReal = Annotated[float, Strict(), AllowInfNan(False), Field(gt=0)]
#: A finite float >= 0.
NonNegativeReal = Annotated[float, Strict(), AllowInfNan(False), Field(ge=0)]
