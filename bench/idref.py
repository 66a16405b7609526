"""The short reference method of the identification, written independently, to measure the tool against.

Not part of the package: a yardstick for ``bench/identify.py --steps`` and the tests.
It does this, and nothing more (the method the accuracy comparison used):

1. central differences of the encoder angles give the velocity and the acceleration;
2. Pinocchio's joint-torque regressor (``computeJointTorqueRegressor``, through
   :meth:`furuta_pin.model.dynamics.FurutaModel.regressor`), restricted to the URDF's
   base parameters, and each candidate effect's law are evaluated per sample;
3. the same zero-phase low-pass (4th-order Butterworth at 2.5 Hz, forward-backward)
   is applied afterwards to every regressor column and to the torque, separately on the
   training and the held-out segment, ``edge`` seconds dropped at their ends;
4. the torque is shifted by half a sample (the held command acts on average at the
   middle of its interval): ``tau_c[k] = (tau[k-1] + tau[k]) / 2``;
5. the base parameters and the effects' coefficients are fitted by least squares on the
   training segment; the held-out residual is reported.

The effects are given (the oracle set of the synthetic case), so that the numbers
measure the regression alone; the reference's F-test selection is not needed for that.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import signal

from furuta_pin.identify.base_params import base_parameters
from furuta_pin.identify.data import MeasuredLog
from furuta_pin.identify.momentum import MomentumRegressor
from furuta_pin.model.dynamics import FurutaModel

__all__ = ["RefConfig", "RefResult", "reference_fit"]


@dataclass(frozen=True)
class RefConfig:
    """Settings of the reference method.

    Attributes:
        cutoff: corner of the low-pass applied to every column and the torque [Hz].
        order: its order (applied forward and backward).
        half_sample: shift the held torque by half a sample.
        holdout: final fraction of the log held out [-].
        edge: seconds dropped at each end of each filtered segment [s].
    """

    cutoff: float = 2.5  # [Hz]
    order: int = 4
    half_sample: bool = True
    holdout: float = 0.3  # [-]
    edge: float = 0.6  # [s]


@dataclass
class RefResult:
    """The reference fit.

    Attributes:
        r_before: held-out ``hypot(rms_arm, rms_pend)`` with the URDF's inertias, no effect [N m].
        r_after: the same after the fit [N m].
        coeffs: the effects' coefficients by name.
    """

    r_before: float
    r_after: float
    coeffs: dict[str, float]


def _laws(v: np.ndarray, effects: dict[str, dict[str, float]]) -> dict[str, np.ndarray]:
    """Per-sample columns (N, 2) of each effect's linear coefficient (the torque per unit coefficient)."""
    out: dict[str, np.ndarray] = {}
    z = np.zeros_like(v[:, 0])
    if "viscous_arm" in effects:
        out["viscous_arm.b"] = np.column_stack((-v[:, 0], z))
    if "coulomb_arm" in effects or "lugre_arm" in effects:
        s = np.sign(v[:, 0])
        out["coulomb.tau_pos"] = np.column_stack((-np.maximum(s, 0.0), z))
        out["coulomb.tau_neg"] = np.column_stack((-np.minimum(s, 0.0), z))
    if "viscous_pendulum" in effects:
        out["viscous_pendulum.b"] = np.column_stack((z, -v[:, 1]))
    return out


def reference_fit(
    log: MeasuredLog,
    model: FurutaModel,
    effects: dict[str, dict[str, float]] | None = None,
    config: RefConfig | None = None,
) -> RefResult:
    """The reference method on ``log`` with the URDF ``model`` and the given effects (see the module)."""
    cfg = config or RefConfig()
    ts = log.ts
    q = log.q
    v = np.gradient(q, ts, axis=0)
    a = np.zeros_like(q)
    a[1:-1] = (q[2:] - 2.0 * q[1:-1] + q[:-2]) / ts**2
    bp = base_parameters(model, MomentumRegressor(model))
    Y = np.array([model.regressor(q[k], v[k], a[k])[:, bp.index] for k in range(log.n)])  # (N, 2, nb)
    tau = log.tau.copy()
    if cfg.half_sample:
        tau[1:] = 0.5 * (log.tau[1:] + log.tau[:-1])
    laws = _laws(v, effects or {})
    sos = signal.butter(cfg.order, cfg.cutoff, fs=1.0 / ts, output="sos")
    split = int(round(log.n * (1.0 - cfg.holdout)))
    e = int(round(cfg.edge / ts))

    def seg(x: np.ndarray, which: str) -> np.ndarray:
        part = x[:split] if which == "train" else x[split:]
        return signal.sosfiltfilt(sos, part, axis=0)[e:-e]

    def rows(which: str) -> tuple[np.ndarray, np.ndarray]:
        cols = [seg(Y, which).reshape(-1, bp.nb)]
        cols += [-seg(c, which).reshape(-1, 1) for c in laws.values()]
        u = np.column_stack((tau, np.zeros_like(tau)))
        y = seg(u, which).reshape(-1) - cols[0] @ bp.nominal
        return np.hstack(cols), y

    A, y = rows("train")
    x = np.linalg.lstsq(A / np.linalg.norm(A, axis=0), y, rcond=1e-6)[0] / np.linalg.norm(A, axis=0)
    Ah, yh = rows("holdout")

    def r(res: np.ndarray) -> float:
        return float(np.hypot(*np.sqrt(np.mean(res.reshape(-1, 2) ** 2, axis=0))))

    return RefResult(r(yh), r(yh - Ah @ x), dict(zip(laws, x[bp.nb :])))
