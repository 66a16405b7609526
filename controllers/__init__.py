"""Controllers of furuta_pin (imported as ``furuta_pin.controllers``).

Every controller implements :class:`furuta_pin.controllers.base.Controller`.
"""

from .base import Controller, StateFeedback

__all__ = ["Controller", "StateFeedback"]
