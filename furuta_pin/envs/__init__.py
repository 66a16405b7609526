"""Gymnasium environments of the Furuta pendulum: ``furuta_pin/Furuta-v0`` and its vector form.

Importing this package registers ``furuta_pin/Furuta-v0`` with Gymnasium (importing
``furuta_pin`` itself does not import Gymnasium). See :mod:`furuta_pin.envs.furuta` for the
spaces, the reward and the termination.
"""

from __future__ import annotations

from furuta_pin.envs.furuta import ENV_ID, FurutaEnv, FurutaVectorEnv, register

__all__ = ["ENV_ID", "FurutaEnv", "FurutaVectorEnv", "register"]

register()
