"""The fixed-step integration scheme shared by the simulator and the observers: classical RK4."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__ = ["rk4_step"]


def rk4_step(f: Callable[[np.ndarray], np.ndarray], s: np.ndarray, h: float) -> np.ndarray:
    """One classical fourth-order Runge-Kutta step of ``ds/dt = f(s)``."""
    k1 = f(s)
    k2 = f(s + 0.5 * h * k1)
    k3 = f(s + 0.5 * h * k2)
    k4 = f(s + h * k3)
    out: np.ndarray = s + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return out
