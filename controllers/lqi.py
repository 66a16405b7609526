"""LQI: linear-quadratic regulation with integral action on the arm angle (Kasahara's title).

The state is augmented with ``xi = int (theta_arm - theta_arm_ref) dt``; the law is

    u_k = -K (x_k - x_ref) - k_i xi_k,     xi_{k+1} = xi_k + ts (theta_arm_k - theta_arm_ref),

with ``x = (theta_arm, theta_pend, dtheta_arm, dtheta_pend)`` (pendulum error
wrapped to [-pi, pi)) and ``u`` the arm torque [N m], positive in the positive
``theta_arm`` direction. The integrator is a forward-Euler accumulator updated
once per call, so the controller must be called once per sample period ``ts``
(the simulator does) and :meth:`LQI.reset` clears it before a run.

Design (:func:`lqi_gain`). The continuous cost ``int x_a' Q x_a + u' R u dt`` on
the augmented state ``x_a = (x, xi)`` (``Q`` is 5 x 5, or its 5 diagonal entries)
is sampled exactly (Van Loan, as MATLAB ``lqrd``) and the discrete Riccati
equation is solved on the *implemented* discrete model: zero-order hold of the
plant, forward-Euler integrator. As ``ts -> 0`` the gain tends to the continuous
LQI gain ``lqr([[A, 0], [e1', 0]], [B; 0], Q, R)``.
"""

from __future__ import annotations

import logging
import math

import numpy as np

from furuta_pin.controllers.base import Controller, wrap_angle
from furuta_pin.controllers.kernel import N_MEM, Kernel, initial_memory, njit
from furuta_pin.errors import ControllerError, DesignError
from furuta_pin.model.dynamics import FurutaModel
from furuta_pin.model.linear import UPRIGHT, check_controllable, discretise_cost, dlqr_gain, linearise, zoh

__all__ = ["LQI", "augmented_continuous", "augmented_discrete", "lqi_gain", "lqi_law"]


@njit
def lqi_law(prm: np.ndarray, mem: np.ndarray, t: float, a: float, p: float, va: float, vp: float) -> float:
    """``u = -K e - k_i xi``, then ``xi += ts e_arm``; ``prm = (K, k_i, ts, x_ref)``, ``xi = mem[N_MEM]``.

    The pendulum error is wrapped to [-pi, pi) (:func:`.base.wrap_angle`); the integrator is the
    kernel's own memory slot after the shared ones (:mod:`.kernel`).
    """
    e0 = a - prm[6]
    e1 = (p - prm[7] + math.pi) % (2.0 * math.pi) - math.pi
    e2 = va - prm[8]
    e3 = vp - prm[9]
    u = -(prm[0] * e0 + prm[1] * e1 + prm[2] * e2 + prm[3] * e3) - prm[4] * mem[N_MEM]
    mem[N_MEM] += prm[5] * e0
    return float(u)


logger = logging.getLogger(__name__)


def augmented_continuous(A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(A_a, B_a) = ([[A, 0], [e1', 0]], [B; 0])``: the plant with ``xi' = theta_arm``."""
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float).reshape(A.shape[0], -1)
    n = A.shape[0]
    Aa = np.zeros((n + 1, n + 1))
    Aa[:n, :n] = A
    Aa[n, 0] = 1.0
    Ba = np.vstack((B, np.zeros((1, B.shape[1]))))
    return Aa, Ba


def augmented_discrete(A: np.ndarray, B: np.ndarray, ts: float) -> tuple[np.ndarray, np.ndarray]:
    """The implemented discrete model: ``x+ = Ad x + Bd u``, ``xi+ = xi + ts theta_arm``."""
    Ad, Bd = zoh(A, B, ts)
    n = Ad.shape[0]
    Aa = np.zeros((n + 1, n + 1))
    Aa[:n, :n] = Ad
    Aa[n, 0] = ts
    Aa[n, n] = 1.0
    Ba = np.vstack((Bd, np.zeros((1, Bd.shape[1]))))
    return Aa, Ba


def lqi_gain(
    A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray | float, ts: float
) -> tuple[np.ndarray, np.ndarray]:
    """The LQI gain ``(K, k_i)`` as one row of 5 numbers, and the Riccati solution.

    Args:
        A: the plant's linearisation (package order).
        B: its input matrix.
        Q: 5 x 5 weight (or its diagonal) on ``(x, xi)``; continuous cost.
        R: input weight; continuous cost.
        ts: the sample period [s].

    Raises:
        DesignError: bad weights or ``ts``, or the augmented plant is not
            controllable (the plant has a zero at ``s = 0`` from torque to arm angle).
    """
    Aa, Ba = augmented_continuous(A, B)
    check_controllable(Aa, Ba, "the plant augmented with the arm-angle integrator")
    cost = discretise_cost(Aa, Ba, Q, R, ts)
    Ad, Bd = augmented_discrete(A, B, ts)
    K, X = dlqr_gain(Ad, Bd, cost.Qd, cost.Rd, cost.Nd)
    return K.reshape(-1), X


class LQI(Controller):
    """State feedback with an integrator on the arm-angle error.

    Args:
        K: state gain, 4 numbers in the package's state order.
        ki: integral gain [N m / (rad s)].
        ts: the sample period [s]: the integrator adds ``ts * error`` per call.
        x_ref: the reference state (default the upright origin).
        name: a label for logs.
    """

    def __init__(
        self,
        K: np.ndarray,
        ki: float,
        ts: float,
        x_ref: np.ndarray | None = None,
        name: str = "lqi",
    ) -> None:
        K = np.asarray(K, dtype=float).reshape(-1)
        if K.shape != (4,) or not np.all(np.isfinite(K)):
            raise ControllerError(f"LQI state gain K must be 4 finite numbers, got {K.tolist()}")
        if not (isinstance(ki, (int, float)) and math.isfinite(ki)):
            raise ControllerError(f"LQI integral gain ki must be a finite number, got {ki!r}")
        if not (isinstance(ts, (int, float)) and math.isfinite(ts) and ts > 0.0):
            raise ControllerError(f"LQI sample period ts must be a finite number > 0 [s], got {ts!r}")
        self.K = K
        self.ki = float(ki)
        self.ts = float(ts)
        self.x_ref = np.zeros(4) if x_ref is None else np.asarray(x_ref, dtype=float).reshape(4)
        self.name = name
        self.xi = 0.0  # [rad s] integral of the arm-angle error

    @property
    def gain(self) -> np.ndarray:
        """The augmented gain ``(K, k_i)``, 5 numbers."""
        return np.append(self.K, self.ki)

    @classmethod
    def from_model(
        cls,
        model: FurutaModel,
        Q: np.ndarray,
        R: np.ndarray | float,
        ts: float,
        x_eq: np.ndarray = UPRIGHT,
    ) -> LQI:
        """Design :func:`lqi_gain` on ``linearise(model, x_eq)``.

        Raises:
            DesignError: see :func:`lqi_gain`.
        """
        if not (isinstance(ts, (int, float)) and math.isfinite(ts) and ts > 0.0):
            raise DesignError(f"sample period ts must be a finite number > 0 [s], got {ts!r}")
        A, B = linearise(model, x_eq)
        K5, _ = lqi_gain(A, B, Q, R, ts)
        return cls(K5[:4], float(K5[4]), ts, x_ref=np.array(x_eq, dtype=float))

    def reset(self) -> None:
        """Clear the integrator."""
        self.xi = 0.0

    def error(self, x: np.ndarray) -> np.ndarray:
        """State error with the pendulum angle wrapped."""
        e = np.asarray(x, dtype=float) - self.x_ref
        e[1] = wrap_angle(e[1])
        out: np.ndarray = e
        return out

    def _params(self) -> np.ndarray:
        return np.concatenate((self.K, [self.ki, self.ts], self.x_ref))

    def kernel(self) -> Kernel:
        """The law as a compiled kernel (:func:`lqi_law`), its integrator in the memory (restored after a run)."""
        mem = np.append(initial_memory(), self.xi)
        return Kernel(lqi_law, self._params(), (self.name, self.name), self._restore, self.name, mem)

    def _restore(self, mem: np.ndarray) -> None:
        self.xi = float(mem[N_MEM])

    def __call__(self, t: float, x: np.ndarray) -> float:
        """Arm torque ``-K e - k_i xi`` [N m]; then the integrator advances by ``ts e_arm`` (:func:`lqi_law`)."""
        mem = np.append(initial_memory(), self.xi)
        u = float(lqi_law(self._params(), mem, t, float(x[0]), float(x[1]), float(x[2]), float(x[3])))
        self.xi = float(mem[N_MEM])
        return u
