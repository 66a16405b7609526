"""The one number validator: numpy scalars accepted, NaN, infinities and bools refused, bounds applied."""

from __future__ import annotations

import math

import numpy as np
import pytest

from furuta_pin.errors import RigError
from furuta_pin.validate import require_number


@pytest.mark.parametrize("value", [np.float32(0.25), np.int64(3), np.float64(1e-9), 2, 0.5])
def test_numpy_and_python_reals_are_accepted_as_floats(value):
    """np.float32, np.int64 and Python numbers pass as the same float value."""
    got = require_number("x", value)
    assert isinstance(got, float) and got == float(value)


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf, True, "1", None, 1j])
def test_non_finite_bools_and_non_reals_are_refused(value):
    """NaN, infinities, bools, strings, None and complex numbers are refused with a line naming the label."""
    with pytest.raises(RigError, match="^the label must be a finite number > 0"):
        require_number("the label", value)


def test_bounds_and_the_infinite_limit():
    """positive refuses 0, non_negative accepts it, any accepts -1; allow_inf accepts inf but never NaN."""
    with pytest.raises(RigError):
        require_number("x", 0.0)
    assert require_number("x", 0.0, bound="non_negative") == 0.0
    assert require_number("x", -1.0, bound="any") == -1.0
    assert require_number("limit", math.inf, allow_inf=True) == math.inf
    with pytest.raises(ValueError, match="math.inf allowed"):
        require_number("limit", math.nan, allow_inf=True, error=ValueError)
