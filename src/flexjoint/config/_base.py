"""The base of every config model."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict


class _Strict(BaseModel):
    # strict: a string or a boolean is not silently taken for a number ("40" -> 40.0, true -> 1.0); an integer
    # is still accepted where a float is expected
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, validate_assignment=True, strict=True)
