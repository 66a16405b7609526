"""Linear-quadratic regulators about an equilibrium: continuous LQR, discrete DLQR and LQRD.

All three are :class:`~furuta_pin.controllers.base.StateFeedback` laws
``u = -K (x - x_ref)`` on the package state ``x = (theta_arm, theta_pend,
dtheta_arm, dtheta_pend)``; ``u`` is the arm torque [N m], positive in the
positive ``theta_arm`` direction. ``Q`` weighs the state in that same order.

* :class:`LQR` minimises ``int x'Qx + u'Ru dt`` on the continuous linearisation;
* :class:`DLQR` minimises ``sum x_k'Q x_k + u_k'R u_k`` on the zero-order-hold model
  (MATLAB ``dlqr(c2d(A, B))``);
* :class:`LQRD` minimises the *continuous* cost for a held input, sampled exactly
  (Van Loan), like MATLAB's ``lqrd``: Kasahara section 3.2 computes its gain so.

Each is built either from a gain (``LQR(K)``) or from a model
(``LQR.from_model(model, Q, R)``), in which case the gain comes from
:func:`furuta_pin.model.linear.linearise` of that model, so every rig gets its own gain.
"""

from __future__ import annotations

import logging

import numpy as np

from furuta_pin.controllers.base import StateFeedback
from furuta_pin.controllers.scales import RigScales
from furuta_pin.errors import ControllerError
from furuta_pin.model.dynamics import FurutaModel
from furuta_pin.model.linear import UPRIGHT, check_controllable, dlqr_gain, linearise, lqr_gain, lqrd, zoh

__all__ = ["BRYSON_ANGLES", "DLQR", "LQR", "LQRD", "bryson_weights", "rig_dlqr"]

logger = logging.getLogger(__name__)


def _positive_ts(ts: float | None) -> float | None:
    if ts is None:
        return None
    if not (isinstance(ts, (int, float)) and np.isfinite(ts) and ts > 0.0):
        raise ControllerError(f"sample period ts must be a finite number > 0 [s], got {ts!r}")
    return float(ts)


class LQR(StateFeedback):
    """Continuous-time LQR state feedback.

    Args:
        K: gain, 4 numbers in the package's state order [N m/rad, N m s/rad].
        x_ref: the equilibrium regulated to (default the upright origin).
        Q: the state weight the gain was designed with (for the record).
        R: the input weight the gain was designed with (for the record).
        name: a label for logs.
    """

    def __init__(
        self,
        K: np.ndarray,
        x_ref: np.ndarray | None = None,
        *,
        Q: np.ndarray | None = None,
        R: np.ndarray | float | None = None,
        name: str = "lqr",
    ) -> None:
        super().__init__(K, x_ref=x_ref, name=name)
        self.Q = None if Q is None else np.asarray(Q, dtype=float)
        self.R = None if R is None else np.asarray(R, dtype=float)

    @classmethod
    def from_model(
        cls, model: FurutaModel, Q: np.ndarray, R: np.ndarray | float, x_eq: np.ndarray = UPRIGHT
    ) -> LQR:
        """Design on ``linearise(model, x_eq)``: ``K = R^-1 B' X`` with ``X`` the CARE solution.

        Raises:
            DesignError: bad weights, or the linearisation is not controllable.
        """
        A, B = linearise(model, x_eq)
        K, _ = lqr_gain(A, B, Q, R)
        logger.debug("LQR gain for %r: %s", model, K)
        return cls(K.reshape(-1), x_ref=np.array(x_eq, dtype=float), Q=Q, R=R)


class _SampledLQR(LQR):
    """An LQR gain designed for a sample period ``ts`` (the shared part of DLQR and LQRD).

    Args:
        K: gain, 4 numbers in the package's state order.
        ts: the sample period the gain was designed for [s].
        x_ref: the equilibrium regulated to (default the upright origin).
        Q: the state weight (for the record).
        R: the input weight (for the record).
        name: a label for logs.
    """

    def __init__(
        self,
        K: np.ndarray,
        ts: float,
        x_ref: np.ndarray | None = None,
        *,
        Q: np.ndarray | None = None,
        R: np.ndarray | float | None = None,
        name: str = "sampled_lqr",
    ) -> None:
        super().__init__(K, x_ref=x_ref, Q=Q, R=R, name=name)
        self.ts = _positive_ts(ts)


class DLQR(_SampledLQR):
    """Discrete-time LQR on the zero-order-hold model, with the weights applied per sample.

    ``Q`` and ``R`` are the per-sample weights; see :class:`_SampledLQR` for the arguments.
    """

    def __init__(self, K: np.ndarray, ts: float, x_ref: np.ndarray | None = None, **kwargs: object) -> None:
        kwargs.setdefault("name", "dlqr")
        super().__init__(K, ts, x_ref, **kwargs)  # type: ignore[arg-type]  # keyword values checked by StateFeedback

    @classmethod
    def from_model(  # type: ignore[override]  # a sampled design needs ts, which LQR.from_model lacks
        cls, model: FurutaModel, Q: np.ndarray, R: np.ndarray | float, ts: float, x_eq: np.ndarray = UPRIGHT
    ) -> DLQR:
        """Design ``dlqr(Ad, Bd, Q, R)`` with ``(Ad, Bd)`` the zero-order hold of ``linearise(model)``.

        Raises:
            DesignError: bad weights, non-positive ``ts``, or not controllable.
        """
        A, B = linearise(model, x_eq)
        Ad, Bd = zoh(A, B, ts)
        check_controllable(Ad, Bd, "the sampled linearisation")
        K, _ = dlqr_gain(Ad, Bd, Q, R)
        return cls(K.reshape(-1), ts, x_ref=np.array(x_eq, dtype=float), Q=Q, R=R)


class LQRD(_SampledLQR):
    """Discrete-time LQR for the continuous cost, sampled exactly (MATLAB ``lqrd``).

    ``Q`` and ``R`` are the continuous weights; see :class:`_SampledLQR` for the arguments.
    """

    def __init__(self, K: np.ndarray, ts: float, x_ref: np.ndarray | None = None, **kwargs: object) -> None:
        kwargs.setdefault("name", "lqrd")
        super().__init__(K, ts, x_ref, **kwargs)  # type: ignore[arg-type]  # keyword values checked by StateFeedback

    @classmethod
    def from_model(  # type: ignore[override]  # a sampled design needs ts, which LQR.from_model lacks
        cls, model: FurutaModel, Q: np.ndarray, R: np.ndarray | float, ts: float, x_eq: np.ndarray = UPRIGHT
    ) -> LQRD:
        """Design :func:`furuta_pin.model.linear.lqrd` on ``linearise(model, x_eq)``.

        Raises:
            DesignError: bad weights, non-positive ``ts``, or not controllable.
        """
        A, B = linearise(model, x_eq)
        K, _ = lqrd(A, B, Q, R, ts)
        return cls(K.reshape(-1), ts, x_ref=np.array(x_eq, dtype=float), Q=Q, R=R)


#: Bryson's rule (Bryson and Ho 1975, section 5.4) for the upright stabiliser: the largest
#: acceptable excursion of each state, in the rig's units (``w0`` the pendulum's natural
#: frequency): arm 1 rad, pendulum 0.1 rad, rates those angles times ``w0``.
BRYSON_ANGLES: tuple[float, float] = (1.0, 0.1)  # [rad] arm, pendulum


def bryson_weights(scales: RigScales) -> tuple[np.ndarray, float]:
    """``Q = diag(1 / x_max^2)``, ``R = 1 / u_max^2`` with the excursions of :data:`BRYSON_ANGLES`.

    ``u_max`` is :attr:`RigScales.torque`: the rig's torque limit, at most its natural torque
    (a 15 N m motor on a 70 g pendulum is not a reason for a stiff loop).
    """
    arm, pend = BRYSON_ANGLES
    x_max = np.array([arm, pend, arm * scales.w0, pend * scales.w0])
    return np.diag(1.0 / x_max**2), 1.0 / scales.torque**2


def rig_dlqr(model: FurutaModel, scales: RigScales) -> DLQR:
    """The DLQR with :func:`bryson_weights`, designed at the run's sample period ``scales.ts``."""
    Q, R = bryson_weights(scales)
    out = DLQR.from_model(model, Q, R, scales.ts)
    out.name = "dlqr"
    return out
