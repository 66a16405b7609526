"""The small interface every controller implements, and linear state feedback.

The simulator calls a controller once per control sample with the time and the
*measured* state ``x = (theta_arm, theta_pend, dtheta_arm, dtheta_pend)``
(quantised angles, estimated rates), and holds the returned arm torque [N m]
until the next sample (zero-order hold).

Sign convention: a positive torque accelerates the arm in the positive
``theta_arm`` direction; state feedback is ``u = -K (x - x_ref)``.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod

import numpy as np

from furuta_pin.controllers.kernel import Kernel, initial_memory, njit
from furuta_pin.errors import ControllerError

__all__ = ["Controller", "StateFeedback", "Wrapper", "feedback_law", "innermost", "wrap_angle"]


def wrap_angle(a: float) -> float:
    """Wrap an angle to [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


class Controller(ABC):
    """A discrete-time arm-torque controller.

    Attributes:
        name: short machine name.
        mode: what the controller is doing now (the supervisor reports
            ``"swing_up"`` or ``"balance"``); logged by the simulator.
    """

    name: str = "controller"

    @property
    def mode(self) -> str:
        """The controller's current mode, logged at each sample."""
        return self.name

    def reset(self) -> None:  # noqa: B027 - optional hook, stateless controllers need nothing
        """Clear internal state before a new run."""

    @abstractmethod
    def __call__(self, t: float, x: np.ndarray) -> float:
        """Arm torque [N m] for the measured state ``x`` at time ``t`` [s]."""


class Wrapper(Controller):
    """A controller around another one (compensation, an observer, a recorder).

    It reports the inner controller's mode and resets it; :func:`innermost` unwraps a chain.

    Attributes:
        inner: the wrapped controller.
    """

    inner: Controller

    @property
    def mode(self) -> str:
        """The inner controller's mode."""
        return self.inner.mode

    def reset(self) -> None:
        """Reset the inner controller."""
        self.inner.reset()


def innermost(controller: Controller) -> Controller:
    """The controller inside any chain of wrappers (itself if it wraps nothing)."""
    while isinstance(controller, Wrapper):
        controller = controller.inner
    return controller


@njit
def feedback_law(
    prm: np.ndarray,
    mem: np.ndarray,
    t: float,
    a: float,
    p: float,
    va: float,
    vp: float,  # noqa: ARG001 - the kernel signature
) -> float:
    """``u = -K (x - x_ref)`` with the pendulum error wrapped to [-pi, pi); ``prm = (K, x_ref)``."""
    e1 = (p - prm[5] + math.pi) % (2.0 * math.pi) - math.pi
    u: float = -(prm[0] * (a - prm[4]) + prm[1] * e1 + prm[2] * (va - prm[6]) + prm[3] * (vp - prm[7]))
    return u


class StateFeedback(Controller):
    """Linear state feedback ``u = -K (x - x_ref)`` about the upright.

    The pendulum error is wrapped to [-pi, pi), so the law balances at any
    multiple of 2 pi; the arm error is not wrapped (the arm is regulated to its
    reference angle, not modulo a turn).

    Args:
        K: gain, 4 numbers in the package's state order.
        x_ref: the reference state (default the origin).
        name: a label for logs.
    """

    def __init__(self, K: np.ndarray, x_ref: np.ndarray | None = None, name: str = "state_feedback"):
        K = np.asarray(K, dtype=float).reshape(-1)
        if K.shape != (4,) or not np.all(np.isfinite(K)):
            raise ControllerError(f"state-feedback gain K must be 4 finite numbers, got {K.tolist()}")
        self.K = K
        self.x_ref = np.zeros(4) if x_ref is None else np.asarray(x_ref, dtype=float).reshape(4)
        self.name = name

    def error(self, x: np.ndarray) -> np.ndarray:
        """State error with the pendulum angle wrapped."""
        e: np.ndarray = np.asarray(x, dtype=float) - self.x_ref
        e[1] = wrap_angle(e[1])
        return e

    def kernel(self) -> Kernel | None:
        """The law as a compiled kernel (:func:`feedback_law` on ``(K, x_ref)``).

        ``None`` for a subclass that changes the law (overrides ``__call__``).
        """
        if type(self).__call__ is not StateFeedback.__call__:
            return None
        return Kernel(
            feedback_law, np.concatenate((self.K, self.x_ref)), (self.name, self.name), name=self.name
        )

    def __call__(self, t: float, x: np.ndarray) -> float:
        """Arm torque ``-K e`` [N m]."""
        return float(
            feedback_law(np.concatenate((self.K, self.x_ref)), _NO_MEMORY, t, x[0], x[1], x[2], x[3])
        )


_NO_MEMORY = initial_memory()
