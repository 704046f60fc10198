"""Building blocks of every configuration model: the scenario's, each world's,
each change kind's and each plugin's ``Params``.

A model derives from :class:`Strict`: unknown keys are errors (a typo must
not be silently ignored; :func:`unknown_key` says which known key it is close
to, "did you mean"), a float must be finite (``nan`` and ``inf`` have no
meaning as a rate, a size or a reward; a key where infinity means "no bound"
declares it with :data:`Bound`), and a validated value is frozen.  Errors that a
validator finds deeper in the data are raised with :func:`invalid`, which
puts them at their key, so every message names the full dotted key.
"""

from __future__ import annotations

import difflib
import math
from typing import Annotated

from pydantic import AfterValidator, AliasChoices, BaseModel, ConfigDict, Field, ValidationError, model_validator
from pydantic_core import InitErrorDetails, PydanticCustomError

#: the message of an unknown key (then, where one is close, " (did you mean 'KEY'?)")
UNKNOWN_KEY = "unknown key"


def known_keys(model: type[BaseModel]) -> list[str]:
    """The keys ``model`` takes in a table: each field's aliases, and its name
    where it has none or the model validates by name too."""
    config = model.model_config
    by_name = bool(config.get("populate_by_name") or config.get("validate_by_name"))
    keys = []
    for name, field in model.model_fields.items():
        aliases = [field.alias] if isinstance(field.alias, str) else []
        alias = field.validation_alias
        if isinstance(alias, str):
            aliases.append(alias)
        elif isinstance(alias, AliasChoices):
            aliases += [c for c in alias.choices if isinstance(c, str)]
        keys += ([name] if by_name or not aliases else []) + aliases
    return list(dict.fromkeys(keys))


def unknown_key(key, known) -> str:
    """``unknown key``, with ``(did you mean 'KEY'?)`` when a known key is close to ``key``."""
    close = difflib.get_close_matches(str(key), list(known), n=1, cutoff=0.6)
    return UNKNOWN_KEY + (f" (did you mean {close[0]!r}?)" if close else "")


def unknown_keys(model: type[BaseModel], data) -> list[str]:
    """The keys of table ``data`` that ``model`` does not take (whatever its ``extra`` setting)."""
    if not isinstance(data, dict):
        return []
    known = set(known_keys(model))
    return [k for k in data if k not in known]


class Strict(BaseModel):
    """A frozen pydantic model that refuses unknown keys (naming a close known one)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    @model_validator(mode="wrap")
    @classmethod
    def _did_you_mean(cls, data, handler):
        """Pydantic's errors, an unknown key of this model's own table worded as
        :func:`unknown_key` words it (the work is done only when validation fails)."""
        try:
            return handler(data)
        except ValidationError as exc:
            errors = exc.errors(include_url=False)
            if not any(e["type"] == "extra_forbidden" and len(e["loc"]) == 1 for e in errors):
                raise
            known = known_keys(cls)
            details = []
            for e in errors:
                if e["type"] == "extra_forbidden" and len(e["loc"]) == 1:
                    kind = PydanticCustomError("extra_forbidden", unknown_key(e["loc"][0], known))
                else:
                    kind = PydanticCustomError(e["type"], e["msg"])
                details.append(InitErrorDetails(type=kind, loc=e["loc"], input=e.get("input")))
            raise ValidationError.from_exception_data(exc.title, details) from None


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

