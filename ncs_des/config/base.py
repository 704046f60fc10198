"""Building blocks of every configuration model: the scenario's, each world's,
each change kind's and each plugin's ``Params``.

A model derives from :class:`Strict`: unknown keys are errors (a typo must
not be silently ignored), a float must be finite (``nan`` and ``inf`` have no
meaning as a rate, a size or a reward; a key where infinity means "no bound"
declares it with :data:`Bound`), and a validated value is frozen.  Errors that a
validator finds deeper in the data are raised with :func:`invalid`, which
puts them at their key, so every message names the full dotted key.
"""

from __future__ import annotations

import math
from typing import Annotated

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, ValidationError
from pydantic_core import InitErrorDetails, PydanticCustomError


class Strict(BaseModel):
    """A frozen pydantic model that refuses unknown keys."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


def ordered(v, what: str = "range"):
    """Check a ``[low, high]`` pair (``None`` passes)."""
    if v is not None and v[0] > v[1]:
        raise ValueError(f"{what} [low, high] needs low <= high")
    return v


#: a ``[low, high]`` pair of numbers, checked to be in order
Range = Annotated[tuple[float, float], AfterValidator(ordered), Field(description="[low, high]")]


def _not_nan(v: float) -> float:
    if math.isnan(v):
        raise ValueError("expected a number, or -inf/inf for none")
    return v


#: a bound: any number, or ``-inf``/``inf`` for none (never ``nan``)
Bound = Annotated[float, Field(allow_inf_nan=True), AfterValidator(_not_nan)]
#: a ``[low, high]`` pair of bounds, ``[-inf, inf]`` for none
Bounds = Annotated[tuple[Bound, Bound], AfterValidator(ordered), Field(description="[low, high], -inf/inf for none")]


def invalid(loc: tuple, message: str, kind: str = "invalid") -> ValidationError:
    """A validation error at ``loc`` (relative to the model being validated)
    with ``message``; raise it from a validator.  ``kind`` is the error type
    (``format_validation`` shows the offending value except for ``invalid``)."""
    error = PydanticCustomError(kind, message)
    return ValidationError.from_exception_data("scenario", [InitErrorDetails(type=error, loc=tuple(loc), input=None)])

