"""Validation of scalar parameters, shared by the parameter dataclasses."""

from __future__ import annotations

import math
from typing import Literal

from .errors import RigError

__all__ = ["require_number"]


def require_number(
    label: str,
    value: object,
    *,
    bound: Literal["positive", "non_negative"] = "positive",
    error: type[ValueError] = RigError,
) -> float:
    """Return ``value`` as a float, or raise a one-line error naming ``label``.

    Args:
        label: what the number is, e.g. ``"Rig field 'arm_length'"``.
        value: the candidate.
        bound: ``"positive"`` (> 0) or ``"non_negative"`` (>= 0).
        error: the exception class to raise (a ``ValueError`` subclass).

    Raises:
        error: ``value`` is not a finite real number within the bound.
    """
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    if ok:
        ok = value > 0.0 if bound == "positive" else value >= 0.0  # type: ignore[operator]
    if not ok:
        text = "> 0" if bound == "positive" else ">= 0"
        raise error(f"{label} must be a finite number {text}, got {value!r}")
    return float(value)  # type: ignore[arg-type]
