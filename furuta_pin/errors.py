"""Exception hierarchy of furuta_pin.

Every error the package raises on bad input derives from :class:`FurutaError`
and also from the matching built-in, so callers may catch either.
"""

from __future__ import annotations

__all__ = [
    "ControllerError",
    "DataError",
    "DesignError",
    "FurutaError",
    "RigError",
    "SimulationError",
    "URDFError",
]


class FurutaError(Exception):
    """Base class of all furuta_pin errors."""


class RigError(FurutaError, ValueError):
    """A rig's physical parameters are missing, non-physical or inconsistent."""


class URDFError(FurutaError, ValueError):
    """A URDF is unreadable or does not describe a two-joint Furuta pendulum."""


class DesignError(FurutaError, ValueError):
    """A controller design request is ill-posed (weights, poles, sample time)."""


class ControllerError(FurutaError, ValueError):
    """A controller was configured wrongly or produced an unusable output."""


class SimulationError(FurutaError, RuntimeError):
    """A simulation cannot proceed (non-finite torque or state)."""


class DataError(FurutaError, ValueError):
    """A measured or simulated log is malformed."""
