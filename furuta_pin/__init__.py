"""furuta_pin: the Furuta (rotary inverted) pendulum on Pinocchio.

State convention: ``x = (theta_arm, theta_pend, dtheta_arm, dtheta_pend)`` in SI
units, ``theta_pend = 0`` upright, ``pi`` hanging.
"""

from __future__ import annotations

import logging
from pathlib import Path as _Path

from .errors import (
    ControllerError,
    DataError,
    DesignError,
    FurutaError,
    RigError,
    SimulationError,
    URDFError,
)
from .model import FurutaModel, load_model
from .rig import DEFAULT_RIG, PRESETS, Rig, get_rig, preset_names

__version__ = "0.1.0"

# Run from a source checkout (``python -m furuta_pin.sim`` at the repository root),
# the sibling folders that setuptools maps into the package (controllers/, viz/,
# urdf/) must resolve too. An installed package has them inside already.
_root = _Path(__file__).resolve().parent.parent
if (_root / "pyproject.toml").is_file() and (_root / "controllers" / "__init__.py").is_file():
    __path__.append(str(_root))  # noqa: F821 - the package's own __path__

logging.getLogger(__name__).addHandler(logging.NullHandler())

__all__ = [
    "DEFAULT_RIG",
    "PRESETS",
    "ControllerError",
    "DataError",
    "DesignError",
    "FurutaError",
    "FurutaModel",
    "Rig",
    "RigError",
    "SimulationError",
    "URDFError",
    "get_rig",
    "load_model",
    "preset_names",
]
