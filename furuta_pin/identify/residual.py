"""The nominal residual by RNEA, and the test for structure left in a residual.

Nominal residual (step 3 of the method). The momentum balance of
:mod:`.regression` evaluated with Pinocchio's recursive algorithms directly (no
regressor): ``p = rnea(q, 0, v) - rnea(q, 0, 0) = M v``, ``g = rnea(q, 0, 0)``,
``C v = rnea(q, v, 0) - g`` and ``dM/dt v`` from the RNEA derivatives
(:meth:`~furuta_pin.model.dynamics.FurutaModel.mass_matrix_dot`), so that
``dL/dq = C^T v - g = dM/dt v - C v - g``. It must equal the regressor with the
URDF's parameters; a test checks that.

Structure test (``unexplained``). A generic probe basis, none of it fitted by the
model, is fitted by ridge regression to the *training* residual and asked to
predict the *held-out* residual. The basis (per joint): ``sin/cos(k theta_arm)``
for k = 1..8, ``sin/cos(k theta_pend)`` for k = 1..3, ``theta_arm``, the rates, their
signed squares, ``tanh(rate / 0.02)`` and the command shifted by 0..3 samples. The
reported *whiteness* is ``1 - max(0, explained)``, with ``explained`` the fraction of
the held-out residual power the probes predict; a residual is *unexplained* when
``explained >= 0.3``: the probes, trained on other data, predict almost a third of
it, so a deterministic effect remains. Quantisation noise and the other
components of the floor are not predictable and leave ``explained`` near 0.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from furuta_pin.identify.momentum import interval_balance
from furuta_pin.identify.regression import Prepared
from furuta_pin.model.dynamics import FurutaModel

__all__ = ["STRUCTURE_THRESHOLD", "Structure", "probe_columns", "rnea_balance", "structure"]

logger = logging.getLogger(__name__)

STRUCTURE_THRESHOLD = (
    0.3  # [-] predicted fraction of the held-out residual power above which structure remains
)


def rnea_balance(model: FurutaModel, q: np.ndarray, v: np.ndarray, ts: float) -> np.ndarray:
    """The torque the model needs over each hold interval, by RNEA, (N - 1, 2) [N m].

    ``(p_{k+1} - p_k) / Ts - mean_k(dL/dq)`` with ``p`` and ``dL/dq`` from Pinocchio's RNEA.
    """
    pm, data = model.pin_model, model.data
    zero = np.zeros(2)
    n = q.shape[0]
    p = np.empty((n, 2))
    h = np.empty((n, 2))
    for k in range(n):
        qp = model.to_pin_q(q[k])
        g = np.array(pin.rnea(pm, data, qp, zero, zero))
        p[k] = np.array(pin.rnea(pm, data, qp, zero, v[k])) - g
        cv = np.array(pin.rnea(pm, data, qp, v[k], zero)) - g
        mdot_v = model.mass_matrix_dot(q[k], v[k]) @ v[k]
        h[k] = mdot_v - cv - g
    return interval_balance(p, h, ts)


def probe_columns(prep: Prepared) -> np.ndarray:
    """The probe basis per interval, (n, 2, k): each feature on the arm row and on the pendulum row."""
    m = prep.interval_mean
    qa, qp = prep.q[:, 0], prep.q[:, 1]
    va, vp = prep.v[:, 0], prep.v[:, 1]
    feats = []
    for k in range(1, 9):
        feats += [m(np.sin(k * qa)), m(np.cos(k * qa))]
    for k in range(1, 4):
        feats += [m(np.sin(k * qp)), m(np.cos(k * qp))]
    feats += [m(qa), m(va), m(vp), m(va * np.abs(va)), m(vp * np.abs(vp)), m(np.tanh(va / 0.02))]
    tau = prep.tau
    for s in range(4):
        feats.append(np.concatenate((np.full(s, tau[0]), tau[: tau.size - s])) if s else tau)
    F = np.stack(feats, axis=1)  # (n, f)
    out = np.zeros((F.shape[0], 2, 2 * F.shape[1]))
    out[:, 0, : F.shape[1]] = F
    out[:, 1, F.shape[1] :] = F
    return out


@dataclass(frozen=True)
class Structure:
    """The structure test of one residual.

    Attributes:
        explained: fraction of the held-out residual power the probes predict (may be < 0).
        whiteness: ``1 - max(0, explained)``.
        unexplained: ``explained >= STRUCTURE_THRESHOLD``.
    """

    explained: float
    whiteness: float
    unexplained: bool


def structure(
    prep: Prepared,
    probes_train: np.ndarray,
    probes_holdout: np.ndarray,
    res_train: np.ndarray,
    res_holdout: np.ndarray,
    ridge: float = 1e-2,  # the 2.5 Hz 4th-order filter leaves few independent samples for 64 probes
) -> Structure:
    """Fit the probes (filtered, both segments given) to the training residual; score on the held-out one."""
    A = probes_train.reshape(-1, probes_train.shape[2])
    y = res_train.reshape(-1)
    norms = np.linalg.norm(A, axis=0)
    norms[norms == 0] = 1.0
    An = A / norms
    G = An.T @ An
    lam = ridge * np.trace(G) / G.shape[0]
    x = np.linalg.solve(G + lam * np.eye(G.shape[0]), An.T @ y) / norms
    pred = probes_holdout.reshape(-1, probes_holdout.shape[2]) @ x
    yh = res_holdout.reshape(-1)
    p0 = float(np.sum(yh**2))
    explained = 1.0 - float(np.sum((yh - pred) ** 2)) / p0 if p0 > 0 else 0.0
    return Structure(explained, 1.0 - max(0.0, explained), explained >= STRUCTURE_THRESHOLD)
