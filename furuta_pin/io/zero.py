"""The pendulum's zero: find the reading at which it hangs, and map it to ``theta_pend = pi``.

The package measures ``theta_pend`` from upright (hanging is ``pi``). Sources measure
from wherever the encoder was at power-up, usually hanging. Detection, in order:

1. **at rest**: the first (then the last) ``rest_window`` seconds of the pendulum
   angle move less than ``rest_motion`` peak to peak. A pendulum at rest hangs, so the
   reading there is the hanging reading. Its nearest multiple of pi decides the
   source's convention: an even multiple means "0 = hanging", an odd one "0 =
   upright" (then no shift is needed). The distance to that multiple is reported; it
   is a zero error of the encoder (or the rest friction) that identify's
   ``pendulum_offset`` may find, so it is not removed here.
2. **gravity fit** when the pendulum never rests: a swinging pendulum obeys
   ``q'' = -w^2 sin(q - q_h) - k cos(q - q_h + pi) a''`` (the second row of (15.6)),
   so the least-squares fit of :func:`gravity_hanging_angle` gives the stable
   equilibrium ``q_h``; again its nearest multiple of pi is taken.
3. **declared**: the format's stated hanging reading, when neither is conclusive.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
from scipy import signal

__all__ = ["PendulumZero", "detect_zero", "gravity_hanging_angle", "smoothed_derivatives"]

logger = logging.getLogger(__name__)

REST_WINDOW = 0.3  # [s]
REST_MOTION = 0.02  # [rad] peak-to-peak motion below which the pendulum is at rest
PI_TOL = 0.35  # [rad] a hanging reading this close to a multiple of pi is accepted
SMOOTH_HZ = 8.0  # [Hz] low-pass corner before differentiating (sign and gravity fits only)


@dataclass(frozen=True)
class PendulumZero:
    """The detected hanging reading.

    Attributes:
        hanging: the multiple of pi taken as the hanging reading [rad].
        estimate: the detected hanging reading before rounding [rad].
        method: ``"rest"``, ``"gravity"`` or ``"declared"``.
    """

    hanging: float  # [rad]
    estimate: float  # [rad]
    method: str

    def note(self) -> str:
        """A one-line statement of what was detected."""
        k = round(self.hanging / math.pi)
        conv = "0 = hanging" if k % 2 == 0 else "0 = upright"
        how = {
            "rest": "pendulum at rest (hanging)",
            "gravity": "stable equilibrium fitted from the swings (gravity fit)",
            "declared": "no rest and no conclusive swing; the format's declared",
        }[self.method]
        return (
            f"pendulum zero: {how} reading {self.estimate:.4f} rad, nearest multiple of pi {k}*pi "
            f"(source convention {conv}; offset {self.estimate - self.hanging:+.4f} rad kept); "
            f"theta_pend = raw - {self.hanging:.6g} + pi"
        )


def smoothed_derivatives(
    x: np.ndarray, ts: float, cutoff: float = SMOOTH_HZ
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Zero-phase low-passed ``x`` and its first two derivatives (central differences)."""
    wn = min(cutoff * 2.0 * ts, 0.9)
    b, a = signal.butter(2, wn)
    xs = signal.filtfilt(b, a, x) if x.size > 3 * max(len(a), len(b)) else x
    v = np.gradient(xs, ts)
    return xs, v, np.gradient(v, ts)


def _rest_reading(x: np.ndarray, n: int) -> float | None:
    seg = x[:n]
    if seg.size >= 3 and float(np.ptp(seg)) < REST_MOTION:
        return float(np.median(seg))
    return None


def gravity_hanging_angle(x: np.ndarray, ts: float, arm: np.ndarray | None = None) -> tuple[float, float]:
    """Fit the pendulum's equation for its stable equilibrium; return ``(q_h, w^2)``.

    ``x'' = A sin x + B cos x + (C cos x + D sin x) a'' + c``: the gravity torque
    ``-w^2 sin(x - q_h)`` gives ``q_h = atan2(B, -A)``; the bracket is the arm's
    coupling ``-k cos(p) a''`` of (15.6) written in the unknown zero (omitted without ``arm``).
    """
    xs, _, acc = smoothed_derivatives(x, ts)
    cols = [np.sin(xs), np.cos(xs), np.ones_like(xs)]
    if arm is not None:
        acc_a = smoothed_derivatives(arm, ts)[2]
        cols += [np.cos(xs) * acc_a, np.sin(xs) * acc_a]
    cut = max(1, int(0.1 / ts))
    basis = np.column_stack(cols)[cut:-cut]
    coef, *_ = np.linalg.lstsq(basis, acc[cut:-cut], rcond=None)
    return float(math.atan2(coef[1], -coef[0])), float(math.hypot(coef[0], coef[1]))


def detect_zero(
    x: np.ndarray, ts: float, declared: float = 0.0, arm: np.ndarray | None = None
) -> PendulumZero:
    """Find the hanging reading of the pendulum angle ``x`` [rad] sampled every ``ts`` s (``arm``: the arm angle)."""
    n = max(3, int(round(REST_WINDOW / ts)))
    for seg in (x, x[::-1]):
        r = _rest_reading(seg, n)
        if r is not None:
            k = round(r / math.pi)
            if abs(r - k * math.pi) <= PI_TOL:
                return PendulumZero(hanging=k * math.pi, estimate=r, method="rest")
    if np.ptp(x) > 0.1 and x.size > int(2.0 / ts):
        qh, w2 = gravity_hanging_angle(x, ts, arm)
        # the fit gives q_h modulo 2 pi: pick the branch nearest the data's median
        qh += 2 * math.pi * round((float(np.median(x)) - qh) / (2 * math.pi))
        k = round(qh / math.pi)
        if w2 > 1.0 and abs(qh - k * math.pi) <= PI_TOL:
            return PendulumZero(hanging=k * math.pi, estimate=qh, method="gravity")
    return PendulumZero(hanging=declared, estimate=declared, method="declared")


def to_upright(x: np.ndarray, zero: PendulumZero, sign: float = 1.0) -> np.ndarray:
    """``theta_pend = sign (x - hanging) + pi`` [rad]."""
    return sign * (x - zero.hanging) + math.pi
