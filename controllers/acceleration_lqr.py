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

import math

import numpy as np

from furuta_pin.controllers.base import Controller
from furuta_pin.controllers.kernel import Kernel, njit
from furuta_pin.controllers.lumped import N_MODEL, model_block, model_terms, pinocchio_terms
from furuta_pin.controllers.pfl import affine_terms, arm_torque
from furuta_pin.errors import ControllerError
from furuta_pin.model.dynamics import FurutaModel
from furuta_pin.model.linear import UPRIGHT, check_controllable, dlqr_gain, linearise, zoh

__all__ = [
    "AccelerationDLQR",
    "acc_dlqr_acceleration",
    "acc_dlqr_law",
    "acc_dlqr_torque",
    "acceleration_linearisation",
]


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


@njit
def acc_dlqr_acceleration(k: np.ndarray, a: float, p: float, va: float, vp: float) -> float:
    """``a = -K e`` [rad/s^2], ``e`` the state with the pendulum angle wrapped to [-pi, pi)."""
    e1 = (p + math.pi) % (2.0 * math.pi) - math.pi
    acc: float = -(k[0] * a + k[1] * e1 + k[2] * va + k[3] * vp)
    return acc


@njit
def acc_dlqr_torque(
    k: np.ndarray,
    a: float,
    p: float,
    va: float,
    vp: float,
    m11: float,
    m12: float,
    m22: float,
    h1: float,
    h2: float,
) -> float:
    """The linearising arm torque [N m] (:mod:`.pfl`) of :func:`acc_dlqr_acceleration`, from ``M`` and ``h``."""
    alpha, beta = affine_terms(m12, m22, h2)
    return arm_torque(m11, m12, h1, alpha, beta, acc_dlqr_acceleration(k, a, p, va, vp))


@njit
def acc_dlqr_law(
    prm: np.ndarray, mem: np.ndarray, t: float, a: float, p: float, va: float, vp: float
) -> float:
    """The acceleration DLQR as a kernel: the model block (:mod:`.lumped`), then ``K`` (4)."""
    m11, m12, m22, h1, h2 = model_terms(prm, a, p, va, vp)[:5]
    return acc_dlqr_torque(prm[N_MODEL:], a, p, va, vp, m11, m12, m22, h1, h2)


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
        """The commanded arm acceleration [rad/s^2] (:func:`acc_dlqr_acceleration`)."""
        x = np.asarray(x, dtype=float)
        return float(acc_dlqr_acceleration(self.K, float(x[0]), float(x[1]), float(x[2]), float(x[3])))

    def kernel(self) -> Kernel | None:
        """The law as a compiled kernel (:func:`acc_dlqr_law`); ``None`` when the closed form is not exact."""
        block = model_block(self.model)
        if block is None:
            return None
        return Kernel(acc_dlqr_law, np.append(block, self.K), (self.name, self.name), name=self.name)

    def __call__(self, t: float, x: np.ndarray) -> float:
        """Arm torque [N m]: :func:`acc_dlqr_torque` on Pinocchio's ``M`` and ``h``."""
        x = np.asarray(x, dtype=float)
        m11, m12, m22, h1, h2 = pinocchio_terms(self.model, x)[:5]
        xs = (float(x[0]), float(x[1]), float(x[2]), float(x[3]))
        return float(acc_dlqr_torque(self.K, *xs, m11, m12, m22, h1, h2))
