"""The one validator of scalar numbers, shared by every parameter record and command line."""

from __future__ import annotations

import math
import numbers
from typing import Literal

from furuta_pin.errors import RigError

__all__ = ["Bound", "require_number"]

Bound = Literal["positive", "non_negative", "any"]

_TEXT = {"positive": "a finite number > 0", "non_negative": "a finite number >= 0", "any": "a finite number"}


def require_number(
    label: str,
    value: object,
    *,
    bound: Bound = "positive",
    error: type[Exception] = RigError,
    allow_inf: bool = False,
) -> float:
    """Return ``value`` as a float, or raise a one-line error naming ``label``.

    Python and numpy reals (``np.float32``, ``np.int64``...) are accepted; ``bool``,
    NaN and infinities are not.

    Args:
        label: what the number is, e.g. ``"Rig field 'arm_length'"``.
        value: the candidate.
        bound: ``"positive"`` (> 0), ``"non_negative"`` (>= 0) or ``"any"`` (finite).
        error: the exception class to raise (the caller's error, e.g. a ``ValueError`` subclass).
        allow_inf: accept ``+inf`` (and ``-inf`` where the bound allows it), e.g. a limit
            for which ``math.inf`` means none.

    Raises:
        error: ``value`` is not a finite real number within the bound.
    """
    ok = isinstance(value, numbers.Real) and not isinstance(value, bool)
    x = float(value) if ok else math.nan  # type: ignore[arg-type]  # checked Real just above
    ok = ok and (math.isfinite(x) or (allow_inf and not math.isnan(x)))
    if ok and bound != "any":
        ok = x > 0.0 if bound == "positive" else x >= 0.0
    if not ok:
        text = (
            _TEXT[bound].replace("a finite number", "a number (math.inf allowed)")
            if allow_inf
            else _TEXT[bound]
        )
        raise error(f"{label} must be {text}, got {value!r}")
    return x
