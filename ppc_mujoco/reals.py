"""Strict number types for the parameter models of scenario files (pydantic).

Integers are accepted where a float is expected; booleans, strings, NaN and infinity are not.
"""

from __future__ import annotations

from typing import Annotated

from pydantic import AllowInfNan, Field, Strict

__all__ = ["Real", "PositiveReal", "NonNegativeReal"]

#: A finite float; integers are accepted, booleans and strings are not.
Real = Annotated[float, Strict(), AllowInfNan(False)]
#: A finite float > 0.
PositiveReal = Annotated[float, Strict(), AllowInfNan(False), Field(gt=0)]
#: A finite float >= 0.
NonNegativeReal = Annotated[float, Strict(), AllowInfNan(False), Field(ge=0)]
