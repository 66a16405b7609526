"""A DLQR on the arm acceleration, applied through collocated partial feedback linearisation.

The torque-input linearisation of a Furuta pendulum is only valid while the arm's effective
inertia ``M11(p) - M12(p)^2 / M22`` stays near its upright value. On a rig whose pendulum
outweighs its arm (``M22`` tens to hundreds of times that inertia) the term
``m1 l1^2 sin^2 p`` of ``M11`` doubles it within a few hundredths of a radian, and a torque
DLQR's verified catch region shrinks to that size. With the arm acceleration ``a`` as the
input, imposed exactly by the linearising torque (:mod:`.pfl`, Acosta (2.17)-(2.18)), the
pendulum row ``M22 ddp = -M12(p) a + M11'(p) da^2 / 2 - V'(p)`` no longer depends on ``M11``:
what is left is the pendulum's own nonlinearity.

The linear model of that loop follows exactly from the torque linearisation ``(A, B)``: the
arm row becomes ``dda = a`` and the pendulum row ``ddp = A4 x + (B4 / B3) (a - A3 x)``
(:func:`acceleration_linearisation`). The gain is the DLQR of its zero-order hold.
"""

from __future__ import annotations

import numpy as np

from furuta_pin.controllers.base import Controller, wrap_angle
from furuta_pin.controllers.pfl import torque_for_arm_acceleration
from furuta_pin.errors import ControllerError
from furuta_pin.model.dynamics import FurutaModel
from furuta_pin.model.linear import UPRIGHT, check_controllable, dlqr_gain, linearise, zoh

__all__ = ["AccelerationDLQR", "acceleration_linearisation"]


def acceleration_linearisation(model: FurutaModel) -> tuple[np.ndarray, np.ndarray]:
    """``(A, B)`` of the upright linearisation with the arm acceleration as the input (4 x 4, 4 x 1)."""
    A, B = linearise(model, UPRIGHT)
    A = np.asarray(A, dtype=float)
    b = np.asarray(B, dtype=float).reshape(4)
    Aa = A.copy()
    Ba = np.zeros(4)
    Aa[2] = 0.0
    Ba[2] = 1.0
    Aa[3] = A[3] - b[3] / b[2] * A[2]
    Ba[3] = b[3] / b[2]
    return Aa, Ba.reshape(4, 1)


class AccelerationDLQR(Controller):
    """``a = -K e`` on the arm acceleration, ``e`` the state error (pendulum wrapped), as a PFL torque.

    Args:
        model: the plant model (the linearising torque).
        K: the gain on the arm acceleration [rad/s^2 per state unit], package order.
        ts: the sample period it was designed at [s].
        name: a label.
    """

    def __init__(self, model: FurutaModel, K: np.ndarray, ts: float, name: str = "acc_dlqr") -> None:
        K = np.asarray(K, dtype=float).reshape(-1)
        if K.shape != (4,) or not np.all(np.isfinite(K)):
            raise ControllerError(f"AccelerationDLQR gain K must be 4 finite numbers, got {K.tolist()}")
        self.model = model
        self.K = K
        self.ts = float(ts)
        self.name = name

    @classmethod
    def design(
        cls, model: FurutaModel, Q: np.ndarray, R: float, ts: float, name: str = "acc_dlqr"
    ) -> AccelerationDLQR:
        """The DLQR of :func:`acceleration_linearisation`'s zero-order hold at ``ts``, weights ``Q``, ``R``.

        Raises:
            DesignError: bad weights, or the sampled model is not controllable.
        """
        Ad, Bd = zoh(*acceleration_linearisation(model), ts)
        check_controllable(Ad, Bd, "the sampled acceleration-input linearisation")
        K, _ = dlqr_gain(Ad, Bd, Q, R)
        return cls(model, K.reshape(-1), ts, name=name)

    def acceleration(self, x: np.ndarray) -> float:
        """The commanded arm acceleration [rad/s^2]."""
        e = np.asarray(x, dtype=float).copy()
        e[1] = wrap_angle(float(e[1]))
        return -float(self.K @ e)

    def __call__(self, t: float, x: np.ndarray) -> float:
        """Arm torque [N m]: the linearising torque of :meth:`acceleration`."""
        x = np.asarray(x, dtype=float)
        return torque_for_arm_acceleration(self.model, x, self.acceleration(x))
