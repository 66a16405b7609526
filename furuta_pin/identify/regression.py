"""The low-noise-floor regression: the momentum balance over each hold interval, low-pass filtered.

Why not RNEA on twice-differentiated angles. At the textbook's encoder
resolution (1600 and 4000 counts per revolution) and 200 Hz, RNEA on smoothed,
twice-differentiated quantised angles leaves, sample by sample, a floor of 11 to
58 % of the RMS command (smoother at 4 to 25 Hz, the true rig; ``bench/identify.py
--table``); only a low-pass filter of the residual brings it down, and that
filter then acts on a nonlinear function of smoothed signals (biased with a
strong smoother). This module never forms an acceleration, and filters a balance
that is linear in the parameters.

Method (the *filtered momentum* form, Gautier's filtered dynamic model, with the
exact zero-order hold of the input):

1. Reconstruct the angles below one encoder count (``RegressionConfig.dequantise``, on by
   default; :mod:`furuta_pin.identify.dequantise`: the posterior mean of a smooth motion inside each reading's count cell), smooth them with
   a zero-phase Butterworth low-pass (``smooth_cutoff``) and take the rates with a 5-point
   central difference of the smoothed angles.
2. Integrate the Euler-Lagrange equations ``dp/dt = tau + dL/dq`` (see
   :mod:`furuta_pin.identify.momentum`) over each hold interval
   ``[t_k, t_{k+1}]``. The commanded torque is constant there (ZOH), so

       (p_{k+1} - p_k) / Ts - mean_k(dL/dq) = tau_k + mean_k(effects),

   exactly; ``mean_k`` is the trapezoid rule. The left side is linear in the
   inertial parameters, its regressor is ``Phi_k`` (per joint, N m per unit
   parameter).
3. Filter every interval series (``Phi``, the torque and each effect's columns)
   with the *same* zero-phase low-pass ``F`` (4th-order Butterworth at ``cutoff``,
   2.5 Hz), separately on the training and the held-out segment, and drop ``edge``
   seconds at the ends of each segment. ``F`` runs on the running sum of the series,
   and the result is differenced (:meth:`Prepared.filtered`). The intervals within
   the angle smoother's reach of a recording's ends are weighted out first
   (:attr:`Prepared.settled`): their rates are the smoother's padding, not the motion.

The torque residual (N m, per joint) is

    r_j = F[ tau_j + sum_e effect_e,j ] - F[ Phi_j ] beta,

the filtered measured torque (``tau_pend = 0``) minus the filtered torque the
model needs along the measured motion. ``torque_rmse_*`` is its RMS on the
held-out segment. On a clean simulated log at 1600/4000 counts per revolution
and 200 Hz the floor is 0.07 to 0.10 % of the RMS commanded torque over excitation
seeds 0 to 5 (0.08 to 0.18 % on the readings as recorded), nearly all of it the arm
encoder's quantisation that the reconstruction leaves (docs/identification.md, "The clean
floor, step by step").
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy import signal

from furuta_pin.errors import DataError
from furuta_pin.identify.data import MeasuredLog
from furuta_pin.identify.dequantise import dequantise
from furuta_pin.identify.momentum import MomentumRegressor, interval_balance

__all__ = ["Prepared", "RegressionConfig", "prepare", "rates", "reading_angles", "recording_starts"]

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class RegressionConfig:
    """Settings of the regression.

    Attributes:
        cutoff: corner frequency of the residual filter ``F`` [Hz].
        filter_order: order of ``F`` (applied forward and backward).
        smooth_cutoff: corner frequency of the angle smoother [Hz]; capped at 0.4 fs.
        smooth_order: order of the angle smoother.
        friction_cutoff: corner frequency of the smoother of the readings' velocity that the
            LuGre column and the friction law's stops use (``v_slow``; the Coulomb column uses the
            dequantised rate ``v``, docs/identification.md, "The interval of each reversal") [Hz].
        edge: seconds dropped at both ends of each filtered segment; None for ``0.75 / cutoff``.
        holdout: the final fraction of the log kept for evaluation.
        integrated: apply ``F`` to the running sum of an interval series and difference the
            result (the same filter inside a segment; at its ends the start-up transient is
            set by the smooth sum, not by one noisy interval); False filters the series
            directly, the earlier form, kept so that ``bench/identify.py --steps`` can measure it.
        settle: weight out the intervals near each recording's ends whose rates the angle
            smoother's padding reaches (:attr:`Prepared.settled`); False keeps them, the earlier
            form, kept so that ``bench/floor.py`` can measure it.
        dequantise: reconstruct each angle below one count before smoothing, where its readings
            lie on an encoder's lattice (:func:`furuta_pin.identify.dequantise.dequantise`);
            False smooths the readings as recorded (the earlier form, kept so that
            ``bench/floor.py`` can measure it). Readings on no lattice are used as recorded.
        snap: the reconstruction's prior scale of each joint's fourth difference per ``ts^4``
            (arm, pendulum) [rad/s^4]; chosen on the clean logs of seeds 0 to 5 (docs/identification.md,
            "The clean floor, step by step").
    """

    cutoff: float = 2.5  # [Hz]
    filter_order: int = 4
    smooth_cutoff: float = 25.0  # [Hz]
    smooth_order: int = 4
    friction_cutoff: float = 8.0  # [Hz]
    edge: float | None = None  # [s]
    holdout: float = 0.3  # [-]
    integrated: bool = True
    settle: bool = True
    dequantise: bool = True
    snap: tuple[float, float] = (3.6e4, 1.45e4)  # [rad/s^4]

    def __post_init__(self) -> None:
        if not (np.isfinite(self.cutoff) and self.cutoff > 0):
            raise DataError(f"RegressionConfig field 'cutoff' must be > 0 Hz, got {self.cutoff!r}")
        if not (np.isfinite(self.smooth_cutoff) and self.smooth_cutoff > 0):
            raise DataError(
                f"RegressionConfig field 'smooth_cutoff' must be > 0 Hz, got {self.smooth_cutoff!r}"
            )
        if not 0.05 <= self.holdout <= 0.6:
            raise DataError(f"RegressionConfig field 'holdout' must be in [0.05, 0.6], got {self.holdout!r}")
        if not (len(self.snap) == 2 and all(np.isfinite(s) and s > 0 for s in self.snap)):
            raise DataError(
                f"RegressionConfig field 'snap' must be two values > 0 rad/s^4, got {self.snap!r}"
            )
        if self.edge is not None and not self.edge >= 0:
            raise DataError(f"RegressionConfig field 'edge' must be >= 0 s, got {self.edge!r}")

    def edge_seconds(self) -> float:
        """Seconds dropped at each segment end [s]."""
        return 0.75 / self.cutoff if self.edge is None else float(self.edge)


def rates(q: np.ndarray, ts: float) -> np.ndarray:
    """5-point central difference along axis 0 (3-point and one-sided at the ends) [unit/s]."""
    q = np.asarray(q, dtype=float)
    out: np.ndarray = np.gradient(q, ts, axis=0)
    if q.shape[0] >= 5:
        out[2:-2] = (-q[4:] + 8.0 * q[3:-1] - 8.0 * q[1:-3] + q[:-4]) / (12.0 * ts)
    return out


def _smooth(q: np.ndarray, ts: float, cutoff: float, order: int) -> np.ndarray:
    fs = 1.0 / ts
    wc = min(cutoff, 0.4 * fs)
    sos = signal.butter(order, wc, fs=fs, output="sos")
    out: np.ndarray = signal.sosfiltfilt(sos, q, axis=0)
    return out


SETTLE_PERIODS = 1.0  # [1 / smooth_cutoff] reach of the angle smoother's end transient, in its periods


def settle_intervals(config: RegressionConfig, ts: float) -> int:
    """Intervals at each recording end whose rates the smoother's padding and the end stencils reach [-].

    :data:`SETTLE_PERIODS` periods of the angle smoother's corner, plus the 5-point stencil's
    two samples.
    """
    wc = min(config.smooth_cutoff, 0.4 / ts)
    return int(math.ceil(SETTLE_PERIODS / (wc * ts) - 1e-9)) + 2  # 1 / (25 Hz * 5 ms) is 8, not 8 + 2e-15


def filter_sos(config: RegressionConfig, ts: float) -> np.ndarray:
    """The residual filter ``F`` of ``config`` at the sample period ``ts``, as second-order sections."""
    out: np.ndarray = signal.butter(
        config.filter_order, min(config.cutoff, 0.45 / ts), fs=1.0 / ts, output="sos"
    )
    return out


def noise_bandwidth(config: RegressionConfig, ts: float) -> float:
    """Noise-equivalent bandwidth of the zero-phase filter ``F``, ``B = int_0^{fs/2} |H(f)|^4 df`` [Hz].

    See :attr:`Prepared.noise_bandwidth`.
    """
    f, h = signal.sosfreqz(filter_sos(config, ts), worN=8192, fs=1.0 / ts)
    return float(np.trapezoid(np.abs(h) ** 4, f))


@dataclass
class Prepared:
    """A log turned into interval-level regression data.

    Attributes:
        log: the measured log.
        config: the regression settings.
        ts: sample period [s].
        q: smoothed angles at the samples (of the dequantised readings, :attr:`RegressionConfig.dequantise`),
            (N, 2) [rad].
        v: rates at the samples, (N, 2) [rad/s].
        v_slow: rates of the readings as recorded, smoothed at ``friction_cutoff``, (N, 2) [rad/s].
        tau: commanded torque per interval, (n,) with ``n = N - 1`` [N m].
        phi: interval regressor of the standard parameters, (n, 2, 20) [N m per unit].
        split: the first interval of the held-out segment.
    """

    log: MeasuredLog
    config: RegressionConfig
    ts: float
    q: np.ndarray
    v: np.ndarray
    v_slow: np.ndarray
    tau: np.ndarray
    phi: np.ndarray
    split: int

    @property
    def n(self) -> int:
        """Number of hold intervals."""
        return int(self.tau.size)

    def interval_mean(self, x: np.ndarray) -> np.ndarray:
        """Trapezoid mean over each interval of sample values ``x`` (N, ...) -> (n, ...)."""
        x = np.asarray(x, dtype=float)
        out: np.ndarray = 0.5 * (x[1:] + x[:-1])
        return out

    @cached_property
    def settled(self) -> np.ndarray:
        """Weight 1 of each interval whose rates are settled, 0 near a recording's ends, (n,) [-].

        The angle smoother's zero-phase padding and the rates' one-sided end stencils are
        not the motion: on a clean log, with the *exact* angles, the balance of the first
        five intervals is off by up to 0.06 N m (against 4e-3 N m rms elsewhere, before
        ``F``), and ``F`` carries that impulse past the ``edge`` into the training rows
        (docs/identification.md, "The clean floor, step by step"). The first and last
        :func:`settle_intervals` intervals of every recording (a log, or a run of equal
        ``segment`` labels) are therefore no equation: every filtered series is weighted by
        this mask before ``F``, so they enter no row whatever the parameters.
        """
        w = np.ones(self.n)
        if not self.config.settle:
            return w
        s = settle_intervals(self.config, self.ts)
        starts = recording_starts(self.log)
        stops = [*starts[1:], self.log.n]
        for a, b in zip(starts, stops):  # samples [a, b): intervals a .. b - 2 lie inside the recording
            w[a : min(a + s, self.n)] = 0.0
            w[max(b - 1 - s, a) : min(b - 1, self.n)] = 0.0
        return w

    @cached_property
    def sos(self) -> np.ndarray:
        """The residual filter ``F`` as second-order sections (designed once)."""
        return filter_sos(self.config, self.ts)

    @cached_property
    def noise_bandwidth(self) -> float:
        """Noise-equivalent bandwidth of the zero-phase filter ``F``, ``B = int_0^{fs/2} |H(f)|^4 df`` [Hz].

        ``|H|^4`` because ``F`` runs forward and backward; for a Butterworth of order ``n`` at
        ``f_c``, ``B = (2n - 1) / (2n) * (pi / 2n) / sin(pi / 2n) * f_c`` (0.83 f_c for n = 2,
        0.90 f_c for n = 4). A filtered series of duration ``T`` holds about ``2 B T``
        independent samples.
        """
        return noise_bandwidth(self.config, self.ts)

    def n_independent(self, m: int) -> float:
        """Independent samples in ``m`` filtered intervals of one joint, ``2 B m Ts`` [-]."""
        return 2.0 * self.noise_bandwidth * m * self.ts

    def segment_slices(self) -> tuple[slice, slice]:
        """Interval slices of the training and the held-out segment (before edge removal)."""
        return slice(0, self.split), slice(self.split, self.n)

    def kept(self, segment: str) -> np.ndarray:
        """Interval indices kept after edge removal in ``"train"`` or ``"holdout"``."""
        sl = self.segment_slices()[0 if segment == "train" else 1]
        e = int(round(self.config.edge_seconds() / self.ts))
        idx = np.arange(sl.start, sl.stop)
        return idx[e : idx.size - e]

    def filtered(self, x: np.ndarray, segment: str) -> np.ndarray:
        """``F`` applied to the interval series ``x`` (n, ...) on one segment, edges dropped."""
        sl = self.segment_slices()[0 if segment == "train" else 1]
        return self.filter_piece(np.asarray(x, dtype=float)[sl], sl.start)

    def filter_piece(self, seg: np.ndarray, start: int | None = None) -> np.ndarray:
        """``F`` on the intervals of one continuous piece (m, ...), its ``edge`` seconds dropped at both ends.

        ``start`` is the piece's first interval in the log: the intervals near a recording's
        ends (:attr:`settled`) are then weighted out before ``F``; None filters ``seg`` as given.
        """
        if start is not None:
            w = self.settled[start : start + seg.shape[0]]
            seg = seg * w.reshape((-1,) + (1,) * (seg.ndim - 1))
        # F commutes with the difference: filter the running sum (an impulse, smooth) and difference it,
        # so that the filter's start-up transient is set by the smooth sum, not by a noisy first interval
        if self.config.integrated:
            s = np.concatenate((np.zeros((1,) + seg.shape[1:]), np.cumsum(seg, axis=0)))
            y = np.diff(signal.sosfiltfilt(self.sos, s, axis=0), axis=0)
        else:
            y = signal.sosfiltfilt(self.sos, seg, axis=0)
        e = int(round(self.config.edge_seconds() / self.ts))
        out: np.ndarray = y[e : seg.shape[0] - e]
        return out


def recording_starts(log: MeasuredLog) -> list[int]:
    """The first sample of each recording of ``log`` (a run of equal ``segment`` labels) [-]."""
    seg = log.segment
    return [0] if seg is None else [0, *(np.flatnonzero(np.diff(seg) != 0) + 1).tolist()]


def reading_angles(
    log: MeasuredLog, config: RegressionConfig, pieces: Sequence[tuple[int, int]]
) -> np.ndarray:
    """The angles the regression smooths, (N, 2) [rad]: the readings, dequantised when ``config.dequantise``.

    Each recording ``[a, b)`` of ``pieces`` is reconstructed alone
    (:func:`furuta_pin.identify.dequantise.dequantise`); the rest detector and ``v_slow`` keep the
    readings as recorded.
    """
    if not config.dequantise:
        return log.q
    return np.column_stack([dequantise(log.q[:, j], log.ts, config.snap[j], pieces) for j in range(2)])


def prepare(log: MeasuredLog, regressor: MomentumRegressor, config: RegressionConfig) -> Prepared:
    """Dequantise and smooth the angles, build the interval regressor and split the log.

    Raises:
        DataError: a segment is too short to keep anything after the filter's edges.
    """
    ts = log.ts
    starts = recording_starts(log)
    angles = reading_angles(log, config, list(zip(starts, [*starts[1:], log.n])))
    q = _smooth(angles, ts, config.smooth_cutoff, config.smooth_order)
    v = rates(q, ts)
    P = regressor.momentum(q, v)
    H = regressor.lagrangian_force(q, v)
    phi = interval_balance(P, H, ts)
    n = phi.shape[0]
    split = int(round(n * (1.0 - config.holdout)))
    e = int(round(config.edge_seconds() / ts))
    if min(split, n - split) <= 2 * e + 50:
        raise DataError(
            f"{log.source}: the held-out segment ({(n - split) * ts:.3g} s) is too short for the filter "
            f"edges ({e * ts:.3g} s each); record a longer log or raise --holdout"
        )
    v_slow = rates(_smooth(log.q, ts, config.friction_cutoff, config.smooth_order), ts)
    return Prepared(
        log=log, config=config, ts=ts, q=q, v=v, v_slow=v_slow, tau=log.tau[:-1].copy(), phi=phi, split=split
    )
