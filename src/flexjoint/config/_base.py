"""The base of every config model."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, ValidationError


class _Strict(BaseModel):
    # strict: a string or a boolean is not silently taken for a number ("40" -> 40.0, true -> 1.0); an integer
    # is still accepted where a float is expected
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, validate_assignment=True, strict=True)

    def __setattr__(self, name, value):
        # validate on assignment (pydantic), with the library's error: flexjoint.ConfigError naming the field, the
        # value and what is allowed, not pydantic's ValidationError. In-place changes of a list (append, pop,
        # item assignment) are not seen here: simulate() validates the whole scenario again before it runs.
        try:
            super().__setattr__(name, value)
        except ValidationError as e:
            from ..errors import ConfigError
            from .scenario import format_validation_error

            msg = format_validation_error(e, model=type(self)).replace(
                "invalid scenario:", f"invalid assignment to {type(self).__name__}.{name}:", 1)
            raise ConfigError(msg) from None
